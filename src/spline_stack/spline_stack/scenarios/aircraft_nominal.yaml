name: aircraft_nominal
description: "Sec 6.3.3: LQR state feedback (6.49) on the linear model without jet nonlinearity; the state error x - x_m only decays from x0 - x_m0."
figures: ["Fig 6.3"]
plant:
  model: aircraft_linear          # (6.48); states rad, rad/s; deflections deg
  params:
    jet_channels: []
    alpha_trim_deg: 5.0           # alpha_deg = 5 + (180/pi) x[0]
    jet_u_trim: 8.0               # jet deflection at trim: mid of the reachable range at 5 deg
  x0: [0.0, 0.01, 0.01, 0.01, 0.001]   # seed x0 = [5 deg, 0.01, 0.01, 0.01, 0.001]
reference:                        # tracked: all five states x -> x_m (outputs alpha, q, beta, p, r)
  type: aircraft_reference_model  # x_m of (6.24), ZOH-matched, K shared with the controller
  order: 1                        # rows [x_m, xdot_m]; the controller recovers r_vec = B^+ (xdot_m - A_m x_m)
  command: {terms: [{amplitude: 3.7, omega: 1.0}]}   # r(t) = 3.7 sin t [deg] (Sec 6.3.3)
  gains: [1.0, 1.0, 1.0]          # r_vec(t) = gains * r(t): the same r on every channel
  x_m0: seed                      # [4 deg, 0.06, 0.05, 0.08, 0.009] -> alpha_m perturbation -1 deg
controller:
  type: aircraft_jet_inverse
  params:
    compensation: none
timing: {dt: 0.001, duration: 60, substeps: 1}
settle_time: 30
realtime: {rate_hz: 1000}
