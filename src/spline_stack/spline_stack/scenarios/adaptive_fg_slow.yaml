name: adaptive_fg_slow
description: "Sec 2.2: f and g both unknown, as adaptive_fg, with y_d = pi cos 0.2t (Sec 1.1's reference)."
figures: ["Fig 2.4"]
plant:
  model: scalar_affine          # xdot = cos x + (2 + sin x) u: f and g unknown to the controller
  params: {f_amp: 1.0, f_freq: 1.0, g0: 2.0, g1: 1.0}
  x0: [0.5]
realtime: {rate_hz: 1000}
controller:
  type: scalar_tracking
  params:
    lam: 2.0
    f_hat: {type: spline, domain: [-4, 4], n: 5, k: 4, theta0: 0.0, gamma: 50.0, lower: -5, upper: 5}
    # Projection keeps every theta_g >= 0.5, so g_hat >= 0.5 everywhere (partition of unity).
    g_hat: {type: spline, domain: [-4, 4], n: 5, k: 4, theta0: 1.0, gamma: 5.0, lower: 0.5, upper: 5}
reference:
  type: sinusoids
  order: 1
  outputs:
    - terms: [{amplitude: pi, omega: 0.2, kind: cos}]   # y_d = pi cos 0.2t (Sec 1.1)
timing: {dt: 0.001, duration: 100, substeps: 1}
settle_time: 50
