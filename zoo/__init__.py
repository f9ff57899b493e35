"""The zoo data shipped with sb3-roundup: hyperparameter files (hyperparams/) and pretrained models (models/).

Installed as the package ``sb3_roundup.zoo_files``, so ``load_pretrained`` finds them from any directory.
"""
