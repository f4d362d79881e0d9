# I-SSGPR on the cross function (inputs in [-1, 1]).
features: 300
lengthscales: 0.2
signal: 0.5
noise: 0.1
