name: slosh_siso_seed_sin
description: "Sec 5.1 as printed: control (5.45) with the normalised-gradient laws (5.52)/(5.53), epsilon = theta_hat^T phi, alpha_i = 0, guarded denominator; a demonstration of why the seed's design fails (docs/slosh_control.md)."
figures: ["Fig 5.1"]
plant:
  model: slosh_siso
  params: {damped: false}
realtime: {rate_hz: 100}
controller:
  type: slosh_siso_seed
  params:
    lam: 1.0                    # lambda_i of (5.45)
    kappa: 1.0                  # (5.48)/(5.49)
    d_min: 1.0e-6               # |z2 g2 + z3 g3| guard [rad/(N s^3)-ish units of the seed's product]
    u_max: 200.0                # F_T limit [N] (ten times what slosh_siso_sin needs)
    inputs: [theta, theta_dot, theta_f_dot, psi]      # (5.17): splines over all four states
    f2: &f4 {type: spline, axes: [{domain: [-0.1, 0.1], n: 1, k: 4}, {domain: [-0.1, 0.1], n: 1, k: 4},
                                  {domain: [-0.6, 0.6], n: 1, k: 4}, {domain: [-0.25, 0.25], n: 1, k: 4}],
             theta0: 0.0, gamma: 5.0, lower: -0.2, upper: 0.2}
    f3: *f4
    # the same priors as slosh_siso_sin (g2: 2 x true); g3 true ~ 1.7e-3
    g2: {<<: *f4, theta0: 0.0056, gamma: 1.0, lower: 0.001, upper: 0.01}
    g3: {<<: *f4, theta0: 0.0034, gamma: 1.0, lower: 0.001, upper: 0.01}
reference:
  type: sinusoids
  order: 4                      # (5.45) needs y_d up to its 4th derivative
  outputs:
    - terms: [{amplitude: 2*pi/180, omega: 1.0}]
timing: {dt: 0.01, duration: 60, substeps: 1}
settle_time: 30
