<!-- The 1D hopper of SEEDS.md: a 1 kg point-like body on compliant ground.
     Height z is the foot's lowest point (the foot sphere sits above the body origin),
     so touchdown is z <= h(x). x is driven by a stiff servo that the hopping
     controller moves at the seed's drift, vx = 1.5 m/s; contact is frictionless
     (condim 1), so the ground acts only along its normal. -->
<mujoco model="hopper">
  <compiler angle="radian"/>
  <worldbody>
    <body name="body" pos="0 0 0">
      <joint name="x" type="slide" axis="1 0 0" limited="false"/>
      <joint name="z" type="slide" axis="0 0 1" limited="false"/>
      <!-- m = 1 kg (SEEDS.md); inertia of a 2 cm sphere, irrelevant on slides -->
      <inertial pos="0 0 0.02" mass="1.0" diaginertia="1.6e-4 1.6e-4 1.6e-4"/>
      <geom name="foot" type="sphere" size="0.02" pos="0 0 0.02" condim="1"/>
    </body>
  </worldbody>
</mujoco>
