name: slosh_siso_sin
description: "Sec 5.1: SISO spacecraft with fuel slosh, y = theta tracks (2 pi/180) sin t; adaptive spline sliding controller with projection (docs/slosh_control.md)."
figures: ["Fig 5.1", "Fig 5.4", "Fig 5.5"]
plant:
  model: slosh_siso             # the seed's undamped model (eps unused): the slosh is a centre
  params: {damped: false}
  # x0 omitted: Sec 5.1.3's theta0 = 2 deg, theta_dot0 = 0.037 deg/s, psi0 = 5 deg, theta_f_dot0 = 0
realtime: {rate_hz: 100}        # 100 Hz: a usual attitude-control rate, >= 300 samples per slosh period
controller:
  type: slosh_siso_adaptive
  params:
    input_scale: [10.0]         # F_T [N] typical size (normalises the allocation / the g_floor test)
    u_max: [2000.0]             # safety limit only; never reached in this run (counted if it were)
    g_floor: 0.05               # |g_hat| * 10 N / 0.01 rad/s^2 < 0.05  <=>  g_hat < 5e-5: damped, counted
    channels:
      - output: theta           # relative degree 2: s = e_dot + lam e
        lam: 1.0
        k: 2.0
        accel_scale: 0.01       # theta_ddot typical size [rad/s^2]
        # f2(theta_dot, theta_f_dot, psi) ~ -mu a^2 b k F_L C sin(psi) cos(psi) + O(rates^2):
        # approximated on (psi, psi_dot), psi_dot = theta_f_dot - theta_dot (grids: docs)
        f_hat: {inputs: [psi, psi_dot], axes: [{domain: [-0.25, 0.25], n: 4, k: 4}, {domain: [-0.6, 0.6], n: 3, k: 4}],
                theta0: 0.0, gamma: 5.0, lower: -0.2, upper: 0.2}
        # g2 depends on psi only; true value 2.82e-3..2.87e-3 rad/(N s^2). Prior 5.6e-3 (a 100 % error).
        # Projection theta_g >= 1e-3 keeps g_hat >= 1e-3 everywhere (partition of unity).
        g_hat:
          - {inputs: [psi], domain: [-0.25, 0.25], n: 2, k: 4, theta0: 0.0056, gamma: 0.01, lower: 0.001, upper: 0.01}
reference:
  type: sinusoids
  order: 4                      # 2 needed by this design; 4 so that the seed-law twin reads the same file shape
  outputs:
    - terms: [{amplitude: 2*pi/180, omega: 1.0}]      # y_d = (2 pi/180) sin t (Fig 5.1 caption)
timing: {dt: 0.01, duration: 60, substeps: 1}
settle_time: 30
