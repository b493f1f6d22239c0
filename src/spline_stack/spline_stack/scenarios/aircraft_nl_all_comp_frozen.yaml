name: aircraft_nl_all_comp_frozen
description: "Frozen twin of aircraft_nl_all_comp (adaptation off): All three inputs through synthetic jets, each with its own adaptive spline inverse and v_eta."
figures: ["Fig 6.2", "Fig 6.5"]
plant:
  model: aircraft_linear          # (6.48); states rad, rad/s; deflections deg
  params:
    jet_channels: [delta_e, delta_a, delta_r]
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
    compensation: adaptive
    adapt: false                 # frozen twin: estimates stay at theta0
    v_eta: true                 # robustifying term (6.47)
    epsilon: 20.0                # eps = 20 (Sec 6.3.3)
    rho: 0.001                   # seed: 0.00017; too thin a boundary layer at 1 kHz (docs)
    error_unit: deg              # s = e^T P B with e in deg, deg/s (the unit of the seed's numbers)
    freeze: at_limit             # saturation rule (docs)
    spline:                      # grids (the seed gives none): docs/aircraft_control.md
      n_v: 8                     # N_hat(v, alpha): v in [v_min, 16] V^2, 8 intervals
      n_alpha_N: 2               #   alpha in [3, 24] deg, 2 intervals (f is affine in alpha)
      u_domain: [0.0, 25.0]      # NI_hat(u, alpha): absolute jet deflection [deg]
      n_u: 10
      n_alpha_s: 7
      k: 4                       # cubic (order 4, degree 3) on every axis
      theta0_N: 1.0              # Sec 6.3.3: all estimates start at 1 (both splines == 1)
      theta0_s: 1.0
      gamma_N: 300.0             # Gamma = 300 I (Sec 6.3.3), for e in deg (error_unit)
      gamma_s: 300.0
      lower_N: -20.0             # projection boxes (6.34)-(6.35)
      upper_N: 40.0
      lower_s: 0.0
      upper_s: 30.0
      kappa_min: 1.0             # floor of the slope factor in the theta_s law [deg/V^2]
      beta0: [0.0, 0.0, 0.0, 0.0]
      gamma_beta: [1.0, 0.1, 0.1, 0.001]
      beta_lower: [0.0, 0.0, 0.0, 0.0]
      beta_upper: [5.0, 0.05, 0.05, 0.0005]
timing: {dt: 0.001, duration: 60, substeps: 1}
settle_time: 30
realtime: {rate_hz: 1000}
