<!--
  A compact humanoid for the course "Reinforcement learning for robots".

  Written for the course (not adapted from gymnasium's humanoid, which has no ankles
  and round feet and so cannot stand under a PD hold). Released under the course's
  MIT licence.

  About 1.4 m tall and 45 kg, 18 actuated joints:
    legs (6 each): hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll
    arms (3 each): shoulder pitch, shoulder roll, elbow
  The trunk ("torso", pelvis and chest as one rigid body) is the floating base.

  Sign conventions (as on most legged robots): positive pitch swings a limb backward,
  so the knee flexes positive and the hip flexes negative; positive ankle pitch points
  the toes down; positive roll on the left side moves the limb outward.

  Actuators are MuJoCo `position` actuators: each is a PD loop
      torque = clip(kp * (target - q) - kv * qdot, -limit, limit)
  evaluated at the physics rate, like the PID-controlled servo of a real robot. The
  control (ctrl) is the joint target in radians; torque limits are `forcerange`.
  `armature` stands for the reflected inertia of a geared motor.

  Only standard geoms (box, capsule, sphere, plane) with rgba colours, so that the
  meshcat viewer can draw the model. Only the floor collides with the body; body parts
  pass through each other (contype 2 / conaffinity 1), which keeps contacts few and
  the step cheap.

  Keyframe "stand" is the standing pose (the source's "URDF default"): knees slightly
  bent, feet flat, arms at the sides, torso leaning 3 degrees forward (see below).
-->
<mujoco model="course_humanoid">
  <compiler angle="radian" autolimits="true"/>
  <!-- 5 ms physics step; the env applies each action for 4 steps: control at 50 Hz. -->
  <option timestep="0.005" integrator="implicitfast"/>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.75 0.85 0.95" rgb2="0.35 0.45 0.6" width="64" height="64"/>
  </asset>

  <visual>
    <global offwidth="640" offheight="480"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>
  </visual>

  <default>
    <joint type="hinge" armature="0.03" damping="0.5" limited="true"/>
    <geom contype="2" conaffinity="1" friction="1.0 0.02 0.001" condim="3"/>
    <position forcelimited="true" ctrllimited="true"/>
    <default class="body">
      <geom rgba="0.85 0.55 0.25 1"/>
    </default>
    <default class="limb">
      <geom rgba="0.25 0.35 0.55 1"/>
    </default>
    <default class="foot">
      <geom rgba="0.15 0.15 0.15 1"/>
    </default>
    <!-- PD gains and torque limits, by joint kind (kp in N m/rad, kv in N m s/rad, N m). -->
    <default class="hip_yaw"><position kp="150" kv="4" forcerange="-60 60"/></default>
    <default class="hip_roll"><position kp="300" kv="6" forcerange="-100 100"/></default>
    <default class="hip_pitch"><position kp="350" kv="7" forcerange="-120 120"/></default>
    <default class="knee"><position kp="400" kv="8" forcerange="-150 150"/></default>
    <default class="ankle_pitch"><position kp="350" kv="6" forcerange="-80 80"/></default>
    <default class="ankle_roll"><position kp="200" kv="4" forcerange="-50 50"/></default>
    <default class="shoulder"><position kp="60" kv="2" forcerange="-40 40"/></default>
    <default class="elbow"><position kp="30" kv="1" forcerange="-25 25"/></default>
  </default>

  <worldbody>
    <light name="sun" pos="0 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" contype="1" conaffinity="1" rgba="0.78 0.8 0.82 1"/>

    <body name="torso" pos="0 0 0.80">
      <freejoint name="root"/>
      <camera name="track" mode="trackcom" pos="1.9 -1.9 0.45" xyaxes="1 1 0 -0.25 0.25 2"/>
      <site name="imu" pos="0 0 0" size="0.01"/>
      <geom name="pelvis" class="body" type="box" size="0.08 0.12 0.06" mass="8"/>
      <geom name="chest" class="body" type="box" pos="0 0 0.26" size="0.09 0.14 0.15" mass="13"/>
      <geom name="head" class="body" type="sphere" pos="0 0 0.52" size="0.09" mass="3"/>

      <!-- left leg -->
      <body name="left_thigh" pos="0 0.09 -0.06">
        <joint name="left_hip_yaw" axis="0 0 1" range="-0.6 0.6"/>
        <joint name="left_hip_roll" axis="1 0 0" range="-0.4 0.6"/>
        <joint name="left_hip_pitch" axis="0 1 0" range="-2.0 0.6"/>
        <geom name="left_thigh" class="limb" type="capsule" fromto="0 0 0 0 0 -0.33" size="0.05" mass="4"/>
        <body name="left_shin" pos="0 0 -0.33">
          <joint name="left_knee" axis="0 1 0" range="0 2.3"/>
          <geom name="left_shin" class="limb" type="capsule" fromto="0 0 0 0 0 -0.32" size="0.04" mass="2.5"/>
          <body name="left_foot" pos="0 0 -0.32">
            <joint name="left_ankle_pitch" axis="0 1 0" range="-0.7 0.9"/>
            <joint name="left_ankle_roll" axis="1 0 0" range="-0.4 0.4"/>
            <geom name="left_foot" class="foot" type="box" pos="0.03 0 -0.045" size="0.11 0.05 0.02" mass="1"/>
            <site name="left_sole" pos="0.03 0 -0.065" size="0.115 0.055 0.02" type="box" rgba="0 0 0 0"/>
          </body>
        </body>
      </body>

      <!-- right leg (mirror image: roll ranges swap sign) -->
      <body name="right_thigh" pos="0 -0.09 -0.06">
        <joint name="right_hip_yaw" axis="0 0 1" range="-0.6 0.6"/>
        <joint name="right_hip_roll" axis="1 0 0" range="-0.6 0.4"/>
        <joint name="right_hip_pitch" axis="0 1 0" range="-2.0 0.6"/>
        <geom name="right_thigh" class="limb" type="capsule" fromto="0 0 0 0 0 -0.33" size="0.05" mass="4"/>
        <body name="right_shin" pos="0 0 -0.33">
          <joint name="right_knee" axis="0 1 0" range="0 2.3"/>
          <geom name="right_shin" class="limb" type="capsule" fromto="0 0 0 0 0 -0.32" size="0.04" mass="2.5"/>
          <body name="right_foot" pos="0 0 -0.32">
            <joint name="right_ankle_pitch" axis="0 1 0" range="-0.7 0.9"/>
            <joint name="right_ankle_roll" axis="1 0 0" range="-0.4 0.4"/>
            <geom name="right_foot" class="foot" type="box" pos="0.03 0 -0.045" size="0.11 0.05 0.02" mass="1"/>
            <site name="right_sole" pos="0.03 0 -0.065" size="0.115 0.055 0.02" type="box" rgba="0 0 0 0"/>
          </body>
        </body>
      </body>

      <!-- left arm -->
      <body name="left_upper_arm" pos="0 0.19 0.36">
        <joint name="left_shoulder_pitch" axis="0 1 0" range="-2.8 1.0"/>
        <joint name="left_shoulder_roll" axis="1 0 0" range="-0.2 2.0"/>
        <geom name="left_upper_arm" class="limb" type="capsule" fromto="0 0 0 0 0 -0.24" size="0.035" mass="1.5"/>
        <body name="left_forearm" pos="0 0 -0.24">
          <joint name="left_elbow" axis="0 -1 0" range="0 2.4"/>
          <geom name="left_forearm" class="limb" type="capsule" fromto="0 0 0 0 0 -0.22" size="0.03" mass="1"/>
          <geom name="left_hand" class="body" type="sphere" pos="0 0 -0.24" size="0.04" mass="0.3"/>
        </body>
      </body>

      <!-- right arm -->
      <body name="right_upper_arm" pos="0 -0.19 0.36">
        <joint name="right_shoulder_pitch" axis="0 1 0" range="-2.8 1.0"/>
        <joint name="right_shoulder_roll" axis="1 0 0" range="-2.0 0.2"/>
        <geom name="right_upper_arm" class="limb" type="capsule" fromto="0 0 0 0 0 -0.24" size="0.035" mass="1.5"/>
        <body name="right_forearm" pos="0 0 -0.24">
          <joint name="right_elbow" axis="0 -1 0" range="0 2.4"/>
          <geom name="right_forearm" class="limb" type="capsule" fromto="0 0 0 0 0 -0.22" size="0.03" mass="1"/>
          <geom name="right_hand" class="body" type="sphere" pos="0 0 -0.24" size="0.04" mass="0.3"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="left_hip_yaw" joint="left_hip_yaw" class="hip_yaw" ctrlrange="-0.6 0.6"/>
    <position name="left_hip_roll" joint="left_hip_roll" class="hip_roll" ctrlrange="-0.4 0.6"/>
    <position name="left_hip_pitch" joint="left_hip_pitch" class="hip_pitch" ctrlrange="-2.0 0.6"/>
    <position name="left_knee" joint="left_knee" class="knee" ctrlrange="0 2.3"/>
    <position name="left_ankle_pitch" joint="left_ankle_pitch" class="ankle_pitch" ctrlrange="-0.7 0.9"/>
    <position name="left_ankle_roll" joint="left_ankle_roll" class="ankle_roll" ctrlrange="-0.4 0.4"/>
    <position name="right_hip_yaw" joint="right_hip_yaw" class="hip_yaw" ctrlrange="-0.6 0.6"/>
    <position name="right_hip_roll" joint="right_hip_roll" class="hip_roll" ctrlrange="-0.6 0.4"/>
    <position name="right_hip_pitch" joint="right_hip_pitch" class="hip_pitch" ctrlrange="-2.0 0.6"/>
    <position name="right_knee" joint="right_knee" class="knee" ctrlrange="0 2.3"/>
    <position name="right_ankle_pitch" joint="right_ankle_pitch" class="ankle_pitch" ctrlrange="-0.7 0.9"/>
    <position name="right_ankle_roll" joint="right_ankle_roll" class="ankle_roll" ctrlrange="-0.4 0.4"/>
    <position name="left_shoulder_pitch" joint="left_shoulder_pitch" class="shoulder" ctrlrange="-2.8 1.0"/>
    <position name="left_shoulder_roll" joint="left_shoulder_roll" class="shoulder" ctrlrange="-0.2 2.0"/>
    <position name="left_elbow" joint="left_elbow" class="elbow" ctrlrange="0 2.4"/>
    <position name="right_shoulder_pitch" joint="right_shoulder_pitch" class="shoulder" ctrlrange="-2.8 1.0"/>
    <position name="right_shoulder_roll" joint="right_shoulder_roll" class="shoulder" ctrlrange="-2.0 0.2"/>
    <position name="right_elbow" joint="right_elbow" class="elbow" ctrlrange="0 2.4"/>
  </actuator>

  <sensor>
    <!-- Normal contact force under each sole (N): for the contact-force reward and for
         telling a stance foot from a swing foot. -->
    <touch name="left_sole_force" site="left_sole"/>
    <touch name="right_sole_force" site="right_sole"/>
    <!-- Horizontal foot velocity, for the feet-clearance reward. -->
    <framelinvel name="left_foot_vel" objtype="site" objname="left_sole"/>
    <framelinvel name="right_foot_vel" objtype="site" objname="right_sole"/>
  </sensor>

  <keyframe>
    <!-- qpos: torso position (3), quaternion (4), then the 18 joints in actuator order.
         Bent knees (hip pitch -0.25, knee 0.4, ankle pitch -0.2) and the torso pitched
         0.05 rad forward, so the feet are flat (0.05 - 0.25 + 0.4 - 0.2 = 0). The small
         forward lean is there because the joints give a little under the robot's weight
         (PD joints are springs): the robot settles upright with its centre of mass over
         the ankles, not behind them, which makes it harder to push over backwards. -->
    <key name="stand"
         qpos="0 0 0.763 0.99969 0 0.025 0
               0 0 -0.25 0.4 -0.2 0
               0 0 -0.25 0.4 -0.2 0
               0.1 0.1 0.3
               0.1 -0.1 0.3"
         ctrl="0 0 -0.25 0.4 -0.2 0
               0 0 -0.25 0.4 -0.2 0
               0.1 0.1 0.3
               0.1 -0.1 0.3"/>
  </keyframe>
</mujoco>
