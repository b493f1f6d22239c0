name: intro_spline_adaptive_frozen
description: "Frozen twin of intro_spline_adaptive: identical settings, adaptation off (f_hat stays 0)."
figures: ["Fig 2.4"]
plant:
  model: scalar_affine          # xdot = cos x + u (1.1)
  params: {}
  x0: [0.0]
timing: {dt: 0.001, duration: 100, substeps: 1}
settle_time: 50                  # the reference has period 10*pi s; settle over the last 50 s
realtime: {rate_hz: 1000}
reference:
  type: sinusoids
  order: 1
  outputs:
    - terms: [{amplitude: pi, omega: 0.2, kind: cos}]   # y_d = pi cos 0.2t (Sec 1.1)
controller:
  type: scalar_tracking
  params:
    lam: 1.0
    adapt: false
    f_hat: {type: spline, domain: [-4, 4], n: 5, k: 4, theta0: 0.0, gamma: 50.0, lower: -5, upper: 5}
