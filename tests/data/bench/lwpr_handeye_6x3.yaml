# Paper A's Table II, as both of its networks use it.
diag_only: true
meta: false
meta_rate: 250
penalty: 1.0e-6
init_alpha: 250
norm_in: 1
norm_out: 1
init_D: 50
w_gen: 0.2
w_prune: 1
init_lambda: 0.999
final_lambda: 0.99999
tau_lambda: 0.9999
init_S2: 1.0e-10
add_threshold: 0.5
kernel: gaussian
update_D: true
