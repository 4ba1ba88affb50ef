<!-- SOLENODON IV (thesis 5.3.2): a six-legged walker, 16 cm wide whisker to whisker and 23 cm
     long whisker to extended rear leg, with left and right drive trains of three legs each.
     Each leg has a swing joint (yaw, fore/aft) and a lift joint, driven by position servos
     whose targets come from ridax.worlds.walker.gait. The whiskers are sensing geoms with no
     contact pairs (microswitches, not bumpers): ridax.worlds.walker.env computes their
     touches from their simulated poses.
     Every geom has contype = conaffinity = 0: only the explicit <pair>s collide. -->
<mujoco model="solenodon">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.01" iterations="4" ls_iterations="8" solver="CG" jacobian="sparse">
    <flag eulerdamp="disable"/>
  </option>
  <custom>
    <numeric name="max_contact_points" data="16"/>
  </custom>
  <default>
    <geom contype="0" conaffinity="0" friction="1 0.01 0.001" solref="0.02 1"/>
    <joint damping="0.2" armature="0.002"/>
    <position kp="4" forcerange="-2 2"/>
    <default class="swing">
      <joint axis="0 0 1" range="-0.6 0.6"/>
    </default>
    <default class="lift">
      <joint axis="1 0 0" range="-0.6 0.6"/>
    </default>
    <default class="leg">
      <geom type="capsule" size="0.006" mass="0.02" rgba="0.3 0.3 0.3 1"/>
    </default>
    <default class="foot">
      <geom type="sphere" size="0.009" mass="0.005" rgba="0.1 0.1 0.1 1"/>
    </default>
    <default class="whisker">
      <geom type="capsule" size="0.003" mass="0.001" rgba="0.9 0.7 0.1 1"/>
    </default>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.05" rgba="0.85 0.85 0.8 1"/>
    <body name="torso" pos="0 0 0.05">
      <freejoint name="root"/>
      <geom name="torso" type="capsule" fromto="-0.065 0 0 0.065 0 0" size="0.035" mass="0.6" rgba="0.2 0.4 0.7 1"/>
      <!-- The legs' reach on each side, for collisions with pylons and the wall (the legs
           themselves do not collide): with them the body is 16 cm wide, as the thesis's. -->
      <geom name="legs_left" type="capsule" fromto="-0.09 0.065 -0.02 0.06 0.065 -0.02" size="0.015" mass="0.001" rgba="0.3 0.3 0.3 0.15"/>
      <geom name="legs_right" type="capsule" fromto="-0.09 -0.065 -0.02 0.06 -0.065 -0.02" size="0.015" mass="0.001" rgba="0.3 0.3 0.3 0.15"/>
      <geom name="whisker_left" class="whisker" fromto="0.09 0.015 0 0.12 0.08 0"/>
      <geom name="whisker_right" class="whisker" fromto="0.09 -0.015 0 0.12 -0.08 0"/>
      <site name="light_left" pos="0.09 0.02 0.03" zaxis="1 1 0"/>
      <site name="light_right" pos="0.09 -0.02 0.03" zaxis="1 -1 0"/>
      <!-- Left legs (front, middle, rear), then right legs. -->
      <body name="hip_lf" pos="0.06 0.03 0">
        <joint name="swing_lf" class="swing"/>
        <joint name="lift_lf" class="lift"/>
        <geom class="leg" fromto="0 0 0 0 0.05 -0.045"/>
        <geom name="foot_lf" class="foot" pos="0 0.05 -0.045"/>
      </body>
      <body name="hip_lm" pos="0 0.035 0">
        <joint name="swing_lm" class="swing"/>
        <joint name="lift_lm" class="lift"/>
        <geom class="leg" fromto="0 0 0 0 0.05 -0.045"/>
        <geom name="foot_lm" class="foot" pos="0 0.05 -0.045"/>
      </body>
      <body name="hip_lr" pos="-0.06 0.03 0">
        <joint name="swing_lr" class="swing"/>
        <joint name="lift_lr" class="lift"/>
        <geom class="leg" fromto="0 0 0 -0.04 0.05 -0.045"/>
        <geom name="foot_lr" class="foot" pos="-0.04 0.05 -0.045"/>
      </body>
      <body name="hip_rf" pos="0.06 -0.03 0">
        <joint name="swing_rf" class="swing"/>
        <joint name="lift_rf" class="lift" axis="-1 0 0"/>
        <geom class="leg" fromto="0 0 0 0 -0.05 -0.045"/>
        <geom name="foot_rf" class="foot" pos="0 -0.05 -0.045"/>
      </body>
      <body name="hip_rm" pos="0 -0.035 0">
        <joint name="swing_rm" class="swing"/>
        <joint name="lift_rm" class="lift" axis="-1 0 0"/>
        <geom class="leg" fromto="0 0 0 0 -0.05 -0.045"/>
        <geom name="foot_rm" class="foot" pos="0 -0.05 -0.045"/>
      </body>
      <body name="hip_rr" pos="-0.06 -0.03 0">
        <joint name="swing_rr" class="swing"/>
        <joint name="lift_rr" class="lift" axis="-1 0 0"/>
        <geom class="leg" fromto="0 0 0 -0.04 -0.05 -0.045"/>
        <geom name="foot_rr" class="foot" pos="-0.04 -0.05 -0.045"/>
      </body>
    </body>
  </worldbody>
  <contact>
    <pair geom1="floor" geom2="foot_lf"/>
    <pair geom1="floor" geom2="foot_lm"/>
    <pair geom1="floor" geom2="foot_lr"/>
    <pair geom1="floor" geom2="foot_rf"/>
    <pair geom1="floor" geom2="foot_rm"/>
    <pair geom1="floor" geom2="foot_rr"/>
    <pair geom1="floor" geom2="torso" condim="1"/>
  </contact>
  <actuator>
    <position name="swing_lf" joint="swing_lf"/>
    <position name="swing_lm" joint="swing_lm"/>
    <position name="swing_lr" joint="swing_lr"/>
    <position name="swing_rf" joint="swing_rf"/>
    <position name="swing_rm" joint="swing_rm"/>
    <position name="swing_rr" joint="swing_rr"/>
    <position name="lift_lf" joint="lift_lf"/>
    <position name="lift_lm" joint="lift_lm"/>
    <position name="lift_lr" joint="lift_lr"/>
    <position name="lift_rf" joint="lift_rf"/>
    <position name="lift_rm" joint="lift_rm"/>
    <position name="lift_rr" joint="lift_rr"/>
  </actuator>
</mujoco>
