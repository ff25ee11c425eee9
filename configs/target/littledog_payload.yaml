# A heavier payload mounted off-centre, and soft ground: mass and contact targets.
name: littledog_payload
robot: littledog
duration_s: 20.0
success_distance_m: 1.2
command_speed_cm_s: 10.0
members:
  payload_0.5kg_front: {set: {body/trunk/mass: '+0.5', body/trunk/com: [0.04, 0.0, 0.0]}}
  payload_0.5kg_side: {set: {body/trunk/mass: '+0.5', body/trunk/com: [0.0, 0.03, 0.0]}}
  payload_1kg_rear: {set: {body/trunk/mass: '+1.0', body/trunk/com: [-0.04, 0.0, 0.0]}}
  soft_ground: {set: {geom/terrain/solref: [0.05, 0.5]}}
  slippery: {set: {geom/.*/friction: 0.35}}   # contact friction is the max of the pair: set all geoms
