# rough board (transfer/terrain.py); other seeds are unseen boards of the same class
kind: rough
height_cm: 3.0
seed: 0
