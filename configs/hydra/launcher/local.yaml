# Local parallel jobs through joblib (hydra-joblib-launcher): s2r eval -m hydra/launcher=local ...
defaults:
  - joblib
n_jobs: 2            # parallel jobs; each job's simulator also uses all cores unless nthread=1
backend: loky
