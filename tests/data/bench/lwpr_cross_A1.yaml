# The reference data's parameter set A1 (tests/data/lwpr/README.md): the
# library's defaults but for these three.
init_D: 50
init_alpha: 250
w_gen: 0.2
