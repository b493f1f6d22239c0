# The scalar loop of Sec 2.2 over the adaptation gain and the initial state.
scenario: intro_spline_adaptive
samples: 32
seed: 7
vary:
  controller.params.f_hat.gamma: {uniform: [10, 100]}
  plant.x0.0: {uniform: [-2, 2]}
