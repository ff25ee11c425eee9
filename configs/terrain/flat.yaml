# flat board (transfer/terrain.py); other seeds are unseen boards of the same class
kind: flat
height_cm: 0.0
seed: 0
