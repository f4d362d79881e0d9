# I-SSGPR on the hand-eye map (image coordinates about +-0.6, head angles in rad).
features: 300
lengthscales: [0.3, 0.3, 0.3, 0.3, 0.3, 0.3]
signal: 1.5
noise: 0.02
