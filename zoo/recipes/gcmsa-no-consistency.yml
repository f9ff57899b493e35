# The ablation of GCMSA's consistency losses (Eq. 26, 29, 30).
description: "gcmsa without consistency (alpha = lambda_scd = beta = 0), trained on the preset"
kind: trained
algo: gcmsa
hyperparams: {alpha: 0.0, lambda_scd: 0.0, beta: 0.0}
