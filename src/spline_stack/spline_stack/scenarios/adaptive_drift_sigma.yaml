name: adaptive_drift_sigma
description: "Parameter drift under bounded measurement noise (docs/adaptive_laws.md): the Sec 2.2 plant xdot = cos x + u, constant y_d = 1 (low excitation), state measured with uniform noise |n_k| <= 0.1, 8-coefficient spline f_hat adapted by sigma-modification, sigma = 0.01."
plant:
  model: scalar_affine          # xdot = cos x + u (1.1)
  params: {}
  x0: [0.0]
  noise: {state: {kind: uniform, bound: 0.1, seed: 3}}   # the controller sees x + n_k
timing: {dt: 0.01, duration: 1000, substeps: 1}
settle_time: 500
realtime: {rate_hz: 100}
reference:
  type: constant
  order: 1
  values: [1.0]
controller:
  type: scalar_tracking
  params:
    lam: 1.0
    f_hat: {type: spline, domain: [-4, 4], n: 5, k: 4, theta0: 0.0, gamma: 50.0, sigma: 0.01}
