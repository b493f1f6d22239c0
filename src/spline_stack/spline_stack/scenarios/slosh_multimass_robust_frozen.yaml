name: slosh_multimass_robust_frozen
description: "Frozen twin (adaptation off) of slosh_multimass_robust. Unmodelled modes: the single-slosh gimbal controller and tilt-free reference of slosh_gimbal_track, unchanged, on the full-order 3-mode model (v_x a state, three damped modes, only psi_1 measured)."
figures: []
plant:
  model: slosh_multimass        # full order (3.42)-(3.47), N = 3 default modes; outputs v_z, theta, psi_1
  params: {n_modes: 3, p: 1.25}  # v_x is a state (starts at 0); psi/psi_dot below read psi_1/psi_dot_1
  # x0 omitted: theta0 = 2 deg, theta_dot0 = 0.037 deg/s, psi_1 = 5 deg, psi_dot_i = -theta_dot0
realtime: {rate_hz: 100}
controller:
  type: slosh_gimbal_adaptive
  params:
    adapt: false
    # Controller inputs: the lateral force F_z = F_T + F_L delta [N] and the moment about the
    # vehicle CM M_c = M + F_L p delta [N m]. g_delta = F_L g_FT + F_L p g_M for every state, so
    # (F_z, M_c) is all the plant feels; the null-space rule picks the (delta, F_T, M) of least
    # (delta/2 deg)^2 + (F_T/50 N)^2 + (M/50 N m)^2 (docs: allocation).
    inputs: [F_z, M_c]
    input_map: {rule: gimbal_null_space, actuator_scale: [0.035, 50.0, 50.0]}
    input_scale: [50.0, 50.0]
    u_max: [5000.0, 5000.0]     # safety limit only; never reached here (counted if it were)
    g_floor: 0.05
    channels:
      - output: v_z             # relative degree 1: s = e + c int(e)  (5.88)
        c_int: 0.5
        k: 1.0
        accel_scale: 0.1        # v_z_dot typical size [m/s^2]
        kinematic: true         # v_z_dot = theta_dot v_x + a_z: the theta_dot v_x part is known
        # Dead zone d0 = 1e-4 m/s on s (v_z's laws only, smooth: they stop while |s| <= d0): above
        # the settled |s| (<= 7.1e-5, mostly the integral's constant offset), 1/870 of the initial
        # 0.087, so the v_z estimates learn in the transient (until 12-22 s) and then hold (docs 4.9).
        f_hat: {inputs: [psi, psi_dot], axes: [{domain: [-0.25, 0.25], n: 4, k: 4}, {domain: [-0.6, 0.6], n: 3, k: 4}],
                theta0: 0.0, gamma: 100.0, lower: -1.0, upper: 1.0, sigma: 0.001, d0: 1.0e-4}
        # Priors: the vehicle without fuel (m_f -> 0): g(F_z) = 1/m, g(M_c) = -b/I.
        # True at psi = 0: 1.58e-3 and -2.85e-3. Boxes keep the signs (see the determinant bound).
        # The priors are 1.3x the truth in every entry but g_theta(F_z), so their ratios (which set
        # how much of the moment leaks into v_z) are right; slow g laws keep them (docs 4.9).
        g_hat:
          - &g {inputs: [psi], domain: [-0.25, 0.25], n: 2, k: 4, theta0: 2.08e-3, gamma: 0.002, lower: 5.0e-4, upper: 4.0e-3, sigma: 0.001, d0: 1.0e-4}
          - {<<: *g, theta0: -3.75e-3, lower: -6.0e-3, upper: -1.0e-3}
        bound: {gamma: 1.0, epsilon: 0.05, sigma: 0.1, eta0: 0.0, upper: 0.5}
        # Slosh damping (docs 4.7): s += a (psi - c_q v_z_d'). On s = 0 the lateral velocity follows
        # -a psi at the slosh frequency, so the lateral acceleration ~ -a psi_dot damps the pendulum
        # (an anti-sway crane's trolley); a = -1 m/s/rad moves the slosh pole from zeta = 0.078 to
        # 0.30. tilt c_q = 0: the tilt-free reference demands no lateral acceleration after t0, so
        # there is no quasi-static tilt to leave out (with the attitude-hold reference of docs 4.7
        # it was -1/a_x = -0.2304 rad s^2/m; keeping it here would command a tilt, docs 4.8).
        slosh_damping: {signal: psi, gain: -1.0, tilt: 0.0}
      - output: theta           # relative degree 2: s = e_dot + lam e  (departure from (5.88))
        lam: 1.0
        k: 6.0                  # error poles -1, -6: a stiff attitude loop keeps theta_dot v_x (which
                                # grows to 260 m/s x theta_dot) out of v_z; k = 2 gave 7x the v_z error
                                # once the slosh is damped (docs 4.7)
        accel_scale: 0.01
        # No dead zone here: theta's s has no integral term, and the f_hat law running on the
        # settled s is what removes the learned f_hat's bias at psi = 0 (docs 4.9).
        f_hat: {inputs: [psi, psi_dot], axes: [{domain: [-0.25, 0.25], n: 4, k: 4}, {domain: [-0.6, 0.6], n: 3, k: 4}],
                theta0: 0.0, gamma: 17.0, lower: -0.2, upper: 0.2, sigma: 0.001}
        # Priors (no fuel): g(F_z) = 0, g(M_c) = 1/I. True at psi = 0: 2.43e-4 and 2.06e-3.
        g_hat:
          - {<<: *g, theta0: 0.0, lower: 0.0, upper: 1.0e-3, gamma: 0.001, d0: 0.0}
          - {<<: *g, theta0: 2.5e-3, lower: 1.0e-3, upper: 4.0e-3, gamma: 0.001, d0: 0.0}
        bound: {gamma: 0.1, epsilon: 0.005, sigma: 0.1, eta0: 0.0, upper: 0.05}
reference:
  # Tilt-free manoeuvre (docs 4.8): v_z_d' is made by pitching, theta_d' v_x(t) = v_z_d', from
  # t0 = pi/(2 omega) = 7.85 s (a zero of cos 0.2t: theta_d' is continuous); before t0 by lateral
  # force. Once a_z,d = 0 the fuel has no quasi-static tilt to hang at. |theta_d| <= 0.53 deg.
  type: slosh_tilt_free
  order: 2
  outputs:
    - terms: [{amplitude: 0.3, omega: 0.2}]   # v_z_d = 0.3 sin(0.2 t) m/s: a lateral velocity correction
    - pitch: {weight: 1.0, pitch_from: 0.0}   # theta_d = (A omega/a_x)(Ci(omega t) - Ci(omega t0)), t >= t0
    - {terms: [], tracked: false}             # psi_d = 0: damped (v_z's slosh_damping), not tracked (rank 2 input, docs)
timing: {dt: 0.01, duration: 60, substeps: 1}
settle_time: 30
