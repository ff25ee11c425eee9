# rocks board (transfer/terrain.py); other seeds are unseen boards of the same class
kind: rocks
height_cm: 8.0
seed: 0
