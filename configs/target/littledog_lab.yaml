# A LittleDog on the lab floor that is not the nominal one: the robot system
# identification is tested on (issue 5). Every Param sysid is asked for is moved off its
# nominal value, by amounts a worn or mis-modelled robot shows: stiffer gearboxes (damping
# x1.6, frictionloss 0.008 N m), heavier rotors (armature x1.3), weaker position loops
# (kp x0.85), a 12 ms command delay (6 physics steps), a payload on the trunk (x1.15) and
# grippier feet (friction 1.3, above the floor's 1.0: MuJoCo uses the larger of the pair, so a foot below the floor's friction would change nothing). Flat ground; record it with the excitation:
#   s2r rollout robot=littledog controller=excite target=littledog_lab episodes=3 \
#       duration_s=20 noise.qpos_std=0.001 noise.qvel_std=0.02 out=target.mcap
name: littledog_lab
robot: littledog
duration_s: 20.0
success_distance_m: 1.2
command_speed_cm_s: 10.0
set:
  joint/.*/damping: '*1.6'
  joint/.*/frictionloss: 0.008
  joint/.*/armature: '*1.3'
  actuator/.*/kp: '*0.85'
  actuator/.*/delay: 0.012
  body/trunk/mass: '*1.15'
  geom/.*_foot/friction: 1.3
members:
  flat: {terrain: {kind: flat}}
