name: slosh_multimass_siso_robust_frozen
description: "Frozen twin (adaptation off) of slosh_multimass_siso_robust. Unmodelled modes and translation: the SISO controller of slosh_siso_sin, unchanged, on the full-order 3-mode model; its F_T is applied as the SISO jet (F_T, M = d F_T); only theta is controlled (v_z drifts by design)."
figures: []
plant:
  model: slosh_multimass        # full order, N = 3 default modes, damped; outputs v_z, theta, psi_1
  params: {n_modes: 3}
  # x0 omitted: theta0 = 2 deg, theta_dot0 = 0.037 deg/s, psi_1 = 5 deg, psi_dot_i = -theta_dot0
realtime: {rate_hz: 100}
controller:
  type: slosh_siso_adaptive
  params:
    adapt: false
    inputs: [F_T]
    # The SISO model's jet acts d aft of the vehicle CM: (delta, F_T, M) = (0, F_T, d F_T)
    input_map: {rule: siso_jet}
    input_scale: [10.0]
    u_max: [2000.0]
    g_floor: 0.05
    channels:                   # identical to slosh_siso_sin; psi, psi_dot read psi_1, psi_dot_1
      - output: theta
        lam: 1.0
        k: 2.0
        accel_scale: 0.01
        f_hat: {inputs: [psi, psi_dot], axes: [{domain: [-0.25, 0.25], n: 4, k: 4}, {domain: [-0.6, 0.6], n: 3, k: 4}],
                theta0: 0.0, gamma: 5.0, lower: -0.2, upper: 0.2}
        g_hat:
          - {inputs: [psi], domain: [-0.25, 0.25], n: 2, k: 4, theta0: 0.0056, gamma: 0.01, lower: 0.001, upper: 0.01}
reference:
  type: sinusoids
  order: 4
  outputs:
    - {terms: [], tracked: false}                     # v_z: not controlled by the SISO design (reported only)
    - terms: [{amplitude: 2*pi/180, omega: 1.0}]      # theta_d = (2 pi/180) sin t, as slosh_siso_sin
    - {terms: [], tracked: false}                     # psi_1: reported only
timing: {dt: 0.01, duration: 60, substeps: 1}
settle_time: 30
