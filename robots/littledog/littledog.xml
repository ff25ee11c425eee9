<!--
LittleDog (Boston Dynamics; DARPA Learning Locomotion, as used in the Stanford paper on
learning and rapid replanning, summarized in /work/shared/SEEDS.md).

Published figures used here (SEEDS.md):
  * total mass about 3 kg               -> 2.0 (trunk) + 4 x 0.25 (leg) = 3.0 kg
  * body length 40 cm                   -> trunk box 0.40 m long
  * legs 15 cm (upper + lower link)     -> thigh 0.075 m + shin 0.075 m (hip to foot centre)
  * 3 joints per leg: two hip joints (abduction about x, flexion about y), one knee (y)
  * hip motors 1.47 N·m, knee 1.02 N·m  -> torque limits in robot.yaml
  * PD at 500 Hz, set-points at 100 Hz  -> timestep and decimation in robot.yaml

Not published, ESTIMATES (chosen to be plausible for a 3 kg robot of this size):
  * body width 14 cm and height 5 cm; hip spacing 32 cm (hips 4 cm in from the body
    ends) and a 2 cm lateral offset from the abduction axis to the leg plane.
  * mass split: trunk 2.0 kg (electronics, battery and the hip motors are in the body);
    per leg 0.25 kg = hip housing 0.08 + thigh 0.12 (carries the knee motor) + shin 0.05
    (foot included).  Only the 3 kg total is published.
  * link radii (thigh 12 mm, shin 8 mm) and foot radius 10 mm (rubber ball foot).
  * joint ranges: abduction +-0.6, flexion [-1.0, 2.0], knee [-2.6, 0.2] rad.
  * motor armature, damping and velocity limit: see robot.yaml.

Inertias assume uniform density in each body's geometry:
  box with full sides a,b,c:  I = m/12 (b²+c², a²+c², a²+b²)
  capsule radius r, segment h (cylinder mass mc, two hemispheres ms, same density):
    I_axis = mc r²/2 + ms 2r²/5
    I_perp = mc (h²/12 + r²/4) + ms (2r²/5 + h²/4 + 3hr/8)
  trunk 2.0 kg box 0.40x0.14x0.05 -> (3.683e-3, 2.708e-2, 2.993e-2) kg·m²
  hip   0.08 kg cube 0.04          -> 2.13e-5 each
  thigh 0.12 kg capsule r 0.012 h 0.075 -> (8.79e-5, 8.79e-5, 8.34e-6)
  shin  0.05 kg capsule r 0.008 h 0.075 -> (3.15e-5, 3.15e-5, 1.56e-6)

Zero joint angles: legs straight down.  Positive flexion swings the foot backward
(rotation about +y), so the standing pose (flex > 0, knee < 0) puts the knee behind the
hip and the foot under it.  No actuators, free joint or floor here: robot.yaml and the
framework (robots/graph.py) add them.  Collision: robot geoms have contype 0 and
conaffinity 1, so they touch the ground (contype = conaffinity = 1) but not each other.
-->
<mujoco model="littledog">
  <compiler angle="radian" autolimits="true"/>
  <!-- implicitfast integrates the PD servos' damping implicitly: stable at 2 ms -->
  <option integrator="implicitfast"/>

  <!-- A named class, not the main default: geoms the framework adds to this spec (the
       ground) must keep MuJoCo's contype = conaffinity = 1. -->
  <default>
    <default class="littledog">
      <geom contype="0" conaffinity="1" friction="1.0 0.005 0.0001" rgba="0.35 0.35 0.4 1"/>
    </default>
  </default>

  <worldbody>
    <body name="trunk" pos="0 0 0.15" childclass="littledog">
      <inertial pos="0 0 0" mass="2.0" diaginertia="3.683e-3 2.708e-2 2.993e-2"/>
      <geom name="trunk_geom" type="box" size="0.20 0.07 0.025" rgba="0.6 0.6 0.65 1"/>

    <body name="FL_hip" pos="0.16 0.07 0">
      <inertial pos="0 0.01 0" mass="0.08" diaginertia="2.13e-05 2.13e-05 2.13e-05"/>
      <joint name="FL_hip_abd" axis="1 0 0" limited="true" range="-0.6 0.6"/>
      <geom name="FL_hip_geom" type="box" size="0.02 0.02 0.02" pos="0 0.01 0"/>
      <body name="FL_thigh" pos="0 0.02 0">
        <inertial pos="0 0 -0.0375" mass="0.12" diaginertia="8.79e-05 8.79e-05 8.34e-06"/>
        <joint name="FL_hip_flex" axis="0 1 0" limited="true" range="-1.0 2.0"/>
        <geom name="FL_thigh_geom" type="capsule" size="0.012" fromto="0 0 0 0 0 -0.075"/>
        <body name="FL_shin" pos="0 0 -0.075">
          <inertial pos="0 0 -0.0375" mass="0.05" diaginertia="3.15e-05 3.15e-05 1.56e-06"/>
          <joint name="FL_knee" axis="0 1 0" limited="true" range="-2.6 0.2"/>
          <geom name="FL_shin_geom" type="capsule" size="0.008" fromto="0 0 0 0 0 -0.075"/>
          <geom name="FL_foot" type="sphere" size="0.01" pos="0 0 -0.075"/>
        </body>
      </body>
    </body>
    <body name="FR_hip" pos="0.16 -0.07 0">
      <inertial pos="0 -0.01 0" mass="0.08" diaginertia="2.13e-05 2.13e-05 2.13e-05"/>
      <joint name="FR_hip_abd" axis="1 0 0" limited="true" range="-0.6 0.6"/>
      <geom name="FR_hip_geom" type="box" size="0.02 0.02 0.02" pos="0 -0.01 0"/>
      <body name="FR_thigh" pos="0 -0.02 0">
        <inertial pos="0 0 -0.0375" mass="0.12" diaginertia="8.79e-05 8.79e-05 8.34e-06"/>
        <joint name="FR_hip_flex" axis="0 1 0" limited="true" range="-1.0 2.0"/>
        <geom name="FR_thigh_geom" type="capsule" size="0.012" fromto="0 0 0 0 0 -0.075"/>
        <body name="FR_shin" pos="0 0 -0.075">
          <inertial pos="0 0 -0.0375" mass="0.05" diaginertia="3.15e-05 3.15e-05 1.56e-06"/>
          <joint name="FR_knee" axis="0 1 0" limited="true" range="-2.6 0.2"/>
          <geom name="FR_shin_geom" type="capsule" size="0.008" fromto="0 0 0 0 0 -0.075"/>
          <geom name="FR_foot" type="sphere" size="0.01" pos="0 0 -0.075"/>
        </body>
      </body>
    </body>
    <body name="HL_hip" pos="-0.16 0.07 0">
      <inertial pos="0 0.01 0" mass="0.08" diaginertia="2.13e-05 2.13e-05 2.13e-05"/>
      <joint name="HL_hip_abd" axis="1 0 0" limited="true" range="-0.6 0.6"/>
      <geom name="HL_hip_geom" type="box" size="0.02 0.02 0.02" pos="0 0.01 0"/>
      <body name="HL_thigh" pos="0 0.02 0">
        <inertial pos="0 0 -0.0375" mass="0.12" diaginertia="8.79e-05 8.79e-05 8.34e-06"/>
        <joint name="HL_hip_flex" axis="0 1 0" limited="true" range="-1.0 2.0"/>
        <geom name="HL_thigh_geom" type="capsule" size="0.012" fromto="0 0 0 0 0 -0.075"/>
        <body name="HL_shin" pos="0 0 -0.075">
          <inertial pos="0 0 -0.0375" mass="0.05" diaginertia="3.15e-05 3.15e-05 1.56e-06"/>
          <joint name="HL_knee" axis="0 1 0" limited="true" range="-2.6 0.2"/>
          <geom name="HL_shin_geom" type="capsule" size="0.008" fromto="0 0 0 0 0 -0.075"/>
          <geom name="HL_foot" type="sphere" size="0.01" pos="0 0 -0.075"/>
        </body>
      </body>
    </body>
    <body name="HR_hip" pos="-0.16 -0.07 0">
      <inertial pos="0 -0.01 0" mass="0.08" diaginertia="2.13e-05 2.13e-05 2.13e-05"/>
      <joint name="HR_hip_abd" axis="1 0 0" limited="true" range="-0.6 0.6"/>
      <geom name="HR_hip_geom" type="box" size="0.02 0.02 0.02" pos="0 -0.01 0"/>
      <body name="HR_thigh" pos="0 -0.02 0">
        <inertial pos="0 0 -0.0375" mass="0.12" diaginertia="8.79e-05 8.79e-05 8.34e-06"/>
        <joint name="HR_hip_flex" axis="0 1 0" limited="true" range="-1.0 2.0"/>
        <geom name="HR_thigh_geom" type="capsule" size="0.012" fromto="0 0 0 0 0 -0.075"/>
        <body name="HR_shin" pos="0 0 -0.075">
          <inertial pos="0 0 -0.0375" mass="0.05" diaginertia="3.15e-05 3.15e-05 1.56e-06"/>
          <joint name="HR_knee" axis="0 1 0" limited="true" range="-2.6 0.2"/>
          <geom name="HR_shin_geom" type="capsule" size="0.008" fromto="0 0 0 0 0 -0.075"/>
          <geom name="HR_foot" type="sphere" size="0.01" pos="0 0 -0.075"/>
        </body>
      </body>
    </body>
    </body>
  </worldbody>
</mujoco>
