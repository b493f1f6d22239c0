# The gimbal slosh loop with the fuel mass 30 % either side of the nominal 50 kg. The controller's
# priors stay those of the scenario: only the simulated plant changes.
scenario: slosh_gimbal_track
samples: 16
seed: 11
vary:
  plant.params.m_f: {uniform: [35, 65]}
