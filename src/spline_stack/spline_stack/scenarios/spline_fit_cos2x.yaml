name: spline_fit_cos2x
description: "Sec 2.1, Fig 2.2: fit f(x) = cos 2x on [0, 5] with the n = 5, k = 4 basis (8 coefficients), by interpolation (2.6) at 8 equally spaced nodes and by least squares."
figures: ["Fig 2.2"]
kind: fit
fit:
  function: {type: cosine, amplitude: 1.0, frequency: 2.0}
  basis: {domain: [0, 5], n: 5, k: 4}
  samples: 200
