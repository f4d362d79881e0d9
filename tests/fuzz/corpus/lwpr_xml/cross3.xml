<?xml version='1.0' encoding='US-ASCII' ?>
<LWPR name='handeye' nIn='2' nOut='1' kernel='Gaussian'>
	<integer name='n_data'> 3 </integer>
	<vector name='mean_x' length='2'>
	     0.000000
	     0.000000
	</vector>
	<vector name='var_x' length='2'>
	     0.000000
	     0.000000
	</vector>
	<integer name='diag_only'> 1 </integer>
	<integer name='update_D'> 1 </integer>
	<integer name='meta'> 0 </integer>
	<scalar name='meta_rate'>   250.000000 </scalar>
	<scalar name='penalty'> 1.000000e-06 </scalar>
	<matrix name='init_alpha' rows='2' columns='2'>
	   250.000000   250.000000
	   250.000000   250.000000
	</matrix>
	<vector name='norm_in' length='2'>
	     1.000000
	     1.000000
	</vector>
	<vector name='norm_out' length='1'>
	     1.000000
	</vector>
	<matrix name='init_D' rows='2' columns='2'>
	    50.000000     0.000000
	     0.000000    50.000000
	</matrix>
	<matrix name='init_M' rows='2' columns='2'>
	     7.071068     0.000000
	     0.000000     7.071068
	</matrix>
	<scalar name='w_gen'>     0.200000 </scalar>
	<scalar name='w_prune'>     1.000000 </scalar>
	<scalar name='init_lambda'>     0.999000 </scalar>
	<scalar name='final_lambda'>     0.999990 </scalar>
	<scalar name='tau_lambda'>     0.999900 </scalar>
	<scalar name='init_S2'> 1.000000e-10 </scalar>
	<scalar name='add_threshold'>     0.500000 </scalar>
	<SubModel out_dim='0' numRFS='3'>
		<integer name='n_pruned'> 0 </integer>
		<ReceptiveField nReg='2'>
			<matrix name='D' rows='2' columns='2'>
			    50.000000     0.000000
			     0.000000    50.000000
			</matrix>
			<matrix name='M' rows='2' columns='2'>
			     7.071068     0.000000
			     0.000000     7.071068
			</matrix>
			<matrix name='alpha' rows='2' columns='2'>
			   250.000000   250.000000
			   250.000000   250.000000
			</matrix>
			<scalar name='beta0'>     0.254584 </scalar>
			<vector name='beta' length='2'>
			     0.000000
			     0.000000
			</vector>
			<vector name='c' length='2'>
			     0.394357
			    -0.712856
			</vector>
			<matrix name='SXresYres' rows='2' columns='2'>
			     0.000000     0.000000
			     0.000000     0.000000
			</matrix>
			<vector name='SSs2' length='2'>
			 1.000000e-10
			 1.000000e-10
			</vector>
			<vector name='SSYres' length='2'>
			     0.000000
			     0.000000
			</vector>
			<matrix name='SSXres' rows='2' columns='2'>
			     0.000000     0.000000
			     0.000000     0.000000
			</matrix>
			<matrix name='U' rows='2' columns='2'>
			     1.000000     0.000000
			     0.000000     1.000000
			</matrix>
			<matrix name='P' rows='2' columns='2'>
			     1.000000     0.000000
			     0.000000     1.000000
			</matrix>
			<vector name='H' length='2'>
			     0.000000
			     0.000000
			</vector>
			<vector name='r' length='2'>
			     0.000000
			     0.000000
			</vector>
			<matrix name='h' rows='2' columns='2'>
			     0.000000     0.000000
			     0.000000     0.000000
			</matrix>
			<matrix name='b' rows='2' columns='2'>
			     5.521461     5.521461
			     0.000000     5.521461
			</matrix>
			<vector name='sum_w' length='2'>
			 1.000000e-10
			 1.000000e-10
			</vector>
			<vector name='sum_e_cv2' length='2'>
			     0.000000
			     0.000000
			</vector>
			<scalar name='sum_e2'> 0.0 </scalar>
			<scalar name='SSp'> 0.0 </scalar>
			<vector name='n_data' length='2'>
			 1.000000e-10
			 1.000000e-10
			</vector>
			<integer name='trustworthy'> 0 </integer>
			<vector name='lambda' length='2'>
			     0.999000
			     0.999000
			</vector>
			<vector name='mean_x' length='2'>
			     0.000000
			     0.000000
			</vector>
			<vector name='var_x' length='2'>
			     0.000000
			     0.000000
			</vector>
			<scalar name='w'> 0.0 </scalar>
			<vector name='s' length='2'>
			     0.000000
			     0.000000
			</vector>
		</ReceptiveField>
		<ReceptiveField nReg='2'>
			<matrix name='D' rows='2' columns='2'>
			    50.000000     0.000000
			     0.000000    50.000000
			</matrix>
			<matrix name='M' rows='2' columns='2'>
			     7.071068     0.000000
			     0.000000     7.071068
			</matrix>
			<matrix name='alpha' rows='2' columns='2'>
			   250.000000   250.000000
			   250.000000   250.000000
			</matrix>
			<scalar name='beta0'>     0.998533 </scalar>
			<vector name='beta' length='2'>
			 -2.159050e-11
			 3.166113e-11
			</vector>
			<vector name='c' length='2'>
			     0.405844
			     0.040873
			</vector>
			<matrix name='SXresYres' rows='2' columns='2'>
			 -2.156891e-21 0.000000e+00
			 3.162947e-21 3.162947e-21
			</matrix>
			<vector name='SSs2' length='2'>
			 9.990000e-11
			 9.990000e-11
			</vector>
			<vector name='SSYres' length='2'>
			 -2.156891e-21
			 3.162947e-21
			</vector>
			<matrix name='SSXres' rows='2' columns='2'>
			 6.101901e-21 0.000000e+00
			 -8.948059e-21 1.312177e-20
			</matrix>
			<matrix name='U' rows='2' columns='2'>
			     1.000000     0.000000
			     0.000000     1.000000
			</matrix>
			<matrix name='P' rows='2' columns='2'>
			 6.108009e-11 0.000000e+00
			 -8.957016e-11 1.313491e-10
			</matrix>
			<vector name='H' length='2'>
			     0.000000
			     0.000000
			</vector>
			<vector name='r' length='2'>
			     0.000000
			     0.000000
			</vector>
			<matrix name='h' rows='2' columns='2'>
			     0.000000     0.000000
			     0.000000     0.000000
			</matrix>
			<matrix name='b' rows='2' columns='2'>
			     5.521461     5.521461
			     0.000000     5.521461
			</matrix>
			<vector name='sum_w' length='2'>
			     0.035928
			     0.035928
			</vector>
			<vector name='sum_e_cv2' length='2'>
			     0.000000
			     0.000000
			</vector>
			<scalar name='sum_e2'> 0.0 </scalar>
			<scalar name='SSp'> 6.913530e-12 </scalar>
			<vector name='n_data' length='2'>
			     1.000000
			     1.000000
			</vector>
			<integer name='trustworthy'> 0 </integer>
			<vector name='lambda' length='2'>
			     0.999000
			     0.999000
			</vector>
			<vector name='mean_x' length='2'>
			     0.148211
			    -0.217343
			</vector>
			<vector name='var_x' length='2'>
			 1.698385e-19
			 3.652275e-19
			</vector>
			<scalar name='w'>     0.035928 </scalar>
			<vector name='s' length='2'>
			 4.121147e-10
			 -6.043405e-10
			</vector>
		</ReceptiveField>
		<ReceptiveField nReg='2'>
			<matrix name='D' rows='2' columns='2'>
			    50.000000     0.000000
			     0.000000    50.000000
			</matrix>
			<matrix name='M' rows='2' columns='2'>
			     7.071068     0.000000
			     0.000000     7.071068
			</matrix>
			<matrix name='alpha' rows='2' columns='2'>
			   250.000000   250.000000
			   250.000000   250.000000
			</matrix>
			<scalar name='beta0'>     0.998533 </scalar>
			<vector name='beta' length='2'>
			     0.000000
			     0.000000
			</vector>
			<vector name='c' length='2'>
			     0.148211
			    -0.217343
			</vector>
			<matrix name='SXresYres' rows='2' columns='2'>
			     0.000000     0.000000
			     0.000000     0.000000
			</matrix>
			<vector name='SSs2' length='2'>
			 1.000000e-10
			 1.000000e-10
			</vector>
			<vector name='SSYres' length='2'>
			     0.000000
			     0.000000
			</vector>
			<matrix name='SSXres' rows='2' columns='2'>
			     0.000000     0.000000
			     0.000000     0.000000
			</matrix>
			<matrix name='U' rows='2' columns='2'>
			     1.000000     0.000000
			     0.000000     1.000000
			</matrix>
			<matrix name='P' rows='2' columns='2'>
			     1.000000     0.000000
			     0.000000     1.000000
			</matrix>
			<vector name='H' length='2'>
			     0.000000
			     0.000000
			</vector>
			<vector name='r' length='2'>
			     0.000000
			     0.000000
			</vector>
			<matrix name='h' rows='2' columns='2'>
			     0.000000     0.000000
			     0.000000     0.000000
			</matrix>
			<matrix name='b' rows='2' columns='2'>
			     5.521461     5.521461
			     0.000000     5.521461
			</matrix>
			<vector name='sum_w' length='2'>
			 1.000000e-10
			 1.000000e-10
			</vector>
			<vector name='sum_e_cv2' length='2'>
			     0.000000
			     0.000000
			</vector>
			<scalar name='sum_e2'> 0.0 </scalar>
			<scalar name='SSp'> 0.0 </scalar>
			<vector name='n_data' length='2'>
			 1.000000e-10
			 1.000000e-10
			</vector>
			<integer name='trustworthy'> 0 </integer>
			<vector name='lambda' length='2'>
			     0.999000
			     0.999000
			</vector>
			<vector name='mean_x' length='2'>
			     0.000000
			     0.000000
			</vector>
			<vector name='var_x' length='2'>
			     0.000000
			     0.000000
			</vector>
			<scalar name='w'> 0.0 </scalar>
			<vector name='s' length='2'>
			     0.000000
			     0.000000
			</vector>
		</ReceptiveField>
	</SubModel>
</LWPR>
