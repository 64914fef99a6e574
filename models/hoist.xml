<!-- Mine hoisting container with four roller cage shoes between two rigid guides.

     Units: SI throughout (m, kg, s, N, rad). Axes: x lateral, from guide A (x < 0)
     to guide B (x > 0); z up the shaft; pitch theta about +y.

     Every number below is a placeholder. hoist_mj.prototype rebuilds this model
     through mujoco.MjSpec from the parameter objects (hoist_mj.params), so the
     MuJoCo prototype and the analytic model share one source of numbers. Where the
     numbers come from: models/README.md.

     Gravity is off: the hoisting rope carries the weight, and the lateral dynamics
     do not depend on it (every centre of mass lies on its joint axes). -->
<mujoco model="hoist">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>

  <option timestep="0.0005" integrator="implicitfast" gravity="0 0 0" cone="pyramidal"/>

  <default>
    <default class="hoist">
      <geom contype="0" conaffinity="0"/>
      <site group="4"/>
      <default class="visual">
        <geom group="2" density="0"/>
      </default>
      <default class="collision">
        <geom group="3"/>
        <!-- A sphere against a box face gives one contact with exact circle-over-edge
             geometry in the plane of motion; a cylinder would give two (line contact). -->
        <default class="roller">
          <geom type="sphere" size="0.15" rgba="0.1 0.1 0.1 0.3"/>
        </default>
        <default class="guide">
          <geom type="box" group="1" rgba="0.55 0.45 0.3 1"/>
        </default>
      </default>
      <default class="shoe">
        <!-- Both slides point into their spring (towards the container): q > 0 is
             compression, measured from rest; springref carries the preload. -->
        <default class="buffer">
          <joint type="slide" stiffness="2e5" damping="3000" springref="-0.02" range="-0.05 0.05"/>
        </default>
        <!-- The tyre: the compliance k_r, c_r between the roller's rigid rim, which
             rides on the guide, and the shoe (see hoist_mj/prototype.py). -->
        <default class="tyre">
          <joint type="slide" stiffness="6e5" damping="500" springref="-0.007"/>
        </default>
      </default>
      <!-- gear -1: the joint axis points into the buffer (compression), and f > 0
           pushes shoe and container apart. -->
      <default class="damper">
        <motor gear="-1"/>
      </default>
    </default>
    <!-- Frictionless rim on guide (the roller rolls), near-rigid and critically
         damped; code sets the time constant from the physics step. -->
    <pair condim="1" margin="0" solref="0.001 1" solimp="0.95 0.95 0.001 0.5 2"/>
  </default>

  <worldbody>
    <body name="guide_a" childclass="hoist">
      <geom name="guide_a" class="guide" size="0.075 0.075 40" pos="-1.225 0 36"/>
      <geom name="guide_a_step" class="guide" size="0.075 0.075 40" pos="-1.205 0 84"/>
    </body>
    <body name="guide_b" childclass="hoist">
      <geom name="guide_b" class="guide" size="0.075 0.075 40" pos="1.225 0 36"/>
      <geom name="guide_b_step" class="guide" size="0.075 0.075 40" pos="1.205 0 84"/>
    </body>

    <body name="carrier" childclass="hoist">
      <joint name="hoist" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>
      <body name="container">
        <joint name="x_c" type="slide" axis="1 0 0"/>
        <joint name="theta" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="10000" diaginertia="55200 55200 55200"/>
        <geom name="container_body" class="visual" type="box" size="0.75 0.6 4" rgba="0.3 0.4 0.6 1"/>
        <site name="container_com" size="0.05"/>
        <site name="container_at_shoe_1" pos="0 0 -4" size="0.05"/>
        <site name="container_at_shoe_2" pos="0 0 -4" size="0.05"/>
        <site name="container_at_shoe_3" pos="0 0 4" size="0.05"/>
        <site name="container_at_shoe_4" pos="0 0 4" size="0.05"/>

        <body name="shoe_1" pos="-1.075 0 -4" childclass="shoe">
          <joint name="shoe_1" class="buffer" axis="1 0 0"/>
          <inertial pos="0 0 0" mass="49" diaginertia="0.5 0.5 0.5"/>
          <geom name="shoe_1_arm" class="visual" type="box" size="0.15 0.08 0.08" pos="0.3 0 0"/>
          <site name="shoe_1" size="0.03"/>
          <body name="roller_1">
            <joint name="tyre_1" class="tyre" axis="1 0 0"/>
            <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
            <geom name="roller_1" class="roller"/>
            <geom name="roller_1_visual" class="visual" type="cylinder" size="0.15 0.05" zaxis="0 1 0"/>
            <site name="roller_1" type="sphere" size="0.15"/>
          </body>
        </body>
        <body name="shoe_2" pos="1.075 0 -4" childclass="shoe">
          <joint name="shoe_2" class="buffer" axis="-1 0 0"/>
          <inertial pos="0 0 0" mass="49" diaginertia="0.5 0.5 0.5"/>
          <geom name="shoe_2_arm" class="visual" type="box" size="0.15 0.08 0.08" pos="-0.3 0 0"/>
          <site name="shoe_2" size="0.03"/>
          <body name="roller_2">
            <joint name="tyre_2" class="tyre" axis="-1 0 0"/>
            <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
            <geom name="roller_2" class="roller"/>
            <geom name="roller_2_visual" class="visual" type="cylinder" size="0.15 0.05" zaxis="0 1 0"/>
            <site name="roller_2" type="sphere" size="0.15"/>
          </body>
        </body>
        <body name="shoe_3" pos="-1.075 0 4" childclass="shoe">
          <joint name="shoe_3" class="buffer" axis="1 0 0"/>
          <inertial pos="0 0 0" mass="49" diaginertia="0.5 0.5 0.5"/>
          <geom name="shoe_3_arm" class="visual" type="box" size="0.15 0.08 0.08" pos="0.3 0 0"/>
          <site name="shoe_3" size="0.03"/>
          <body name="roller_3">
            <joint name="tyre_3" class="tyre" axis="1 0 0"/>
            <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
            <geom name="roller_3" class="roller"/>
            <geom name="roller_3_visual" class="visual" type="cylinder" size="0.15 0.05" zaxis="0 1 0"/>
            <site name="roller_3" type="sphere" size="0.15"/>
          </body>
        </body>
        <body name="shoe_4" pos="1.075 0 4" childclass="shoe">
          <joint name="shoe_4" class="buffer" axis="-1 0 0"/>
          <inertial pos="0 0 0" mass="49" diaginertia="0.5 0.5 0.5"/>
          <geom name="shoe_4_arm" class="visual" type="box" size="0.15 0.08 0.08" pos="-0.3 0 0"/>
          <site name="shoe_4" size="0.03"/>
          <body name="roller_4">
            <joint name="tyre_4" class="tyre" axis="-1 0 0"/>
            <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
            <geom name="roller_4" class="roller"/>
            <geom name="roller_4_visual" class="visual" type="cylinder" size="0.15 0.05" zaxis="0 1 0"/>
            <site name="roller_4" type="sphere" size="0.15"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <contact>
    <pair name="roller_1_guide_a" geom1="roller_1" geom2="guide_a"/>
    <pair name="roller_1_guide_a_step" geom1="roller_1" geom2="guide_a_step"/>
    <pair name="roller_2_guide_b" geom1="roller_2" geom2="guide_b"/>
    <pair name="roller_2_guide_b_step" geom1="roller_2" geom2="guide_b_step"/>
    <pair name="roller_3_guide_a" geom1="roller_3" geom2="guide_a"/>
    <pair name="roller_3_guide_a_step" geom1="roller_3" geom2="guide_a_step"/>
    <pair name="roller_4_guide_b" geom1="roller_4" geom2="guide_b"/>
    <pair name="roller_4_guide_b_step" geom1="roller_4" geom2="guide_b_step"/>
  </contact>

  <actuator>
    <!-- The hoist holds the carrier at the hoisting speed; implicitfast treats kv
         implicitly, so a stiff drive is stable. -->
    <velocity name="hoist_drive" joint="hoist" kv="1e7"/>
    <motor name="damper_1" joint="shoe_1" class="damper"/>
    <motor name="damper_2" joint="shoe_2" class="damper"/>
    <motor name="damper_3" joint="shoe_3" class="damper"/>
    <motor name="damper_4" joint="shoe_4" class="damper"/>
  </actuator>

  <sensor>
    <framepos name="container_pos" objtype="site" objname="container_com"/>
    <framelinvel name="container_vel" objtype="site" objname="container_com"/>
    <framelinacc name="container_acc" objtype="site" objname="container_com"/>
    <jointpos name="container_pitch" joint="theta"/>
    <jointvel name="container_pitch_rate" joint="theta"/>
    <jointpos name="shoe_1_pos" joint="shoe_1"/>
    <jointpos name="shoe_2_pos" joint="shoe_2"/>
    <jointpos name="shoe_3_pos" joint="shoe_3"/>
    <jointpos name="shoe_4_pos" joint="shoe_4"/>
    <jointvel name="shoe_1_vel" joint="shoe_1"/>
    <jointvel name="shoe_2_vel" joint="shoe_2"/>
    <jointvel name="shoe_3_vel" joint="shoe_3"/>
    <jointvel name="shoe_4_vel" joint="shoe_4"/>
    <jointpos name="tyre_1_pos" joint="tyre_1"/>
    <jointpos name="tyre_2_pos" joint="tyre_2"/>
    <jointpos name="tyre_3_pos" joint="tyre_3"/>
    <jointpos name="tyre_4_pos" joint="tyre_4"/>
    <jointvel name="tyre_1_vel" joint="tyre_1"/>
    <jointvel name="tyre_2_vel" joint="tyre_2"/>
    <jointvel name="tyre_3_vel" joint="tyre_3"/>
    <jointvel name="tyre_4_vel" joint="tyre_4"/>
    <framepos name="shoe_1_lab_pos" objtype="site" objname="shoe_1"/>
    <framepos name="shoe_2_lab_pos" objtype="site" objname="shoe_2"/>
    <framepos name="shoe_3_lab_pos" objtype="site" objname="shoe_3"/>
    <framepos name="shoe_4_lab_pos" objtype="site" objname="shoe_4"/>
    <framelinvel name="shoe_1_lab_vel" objtype="site" objname="shoe_1"/>
    <framelinvel name="shoe_2_lab_vel" objtype="site" objname="shoe_2"/>
    <framelinvel name="shoe_3_lab_vel" objtype="site" objname="shoe_3"/>
    <framelinvel name="shoe_4_lab_vel" objtype="site" objname="shoe_4"/>
    <framelinvel name="container_at_shoe_1_vel" objtype="site" objname="container_at_shoe_1"/>
    <framelinvel name="container_at_shoe_2_vel" objtype="site" objname="container_at_shoe_2"/>
    <framelinvel name="container_at_shoe_3_vel" objtype="site" objname="container_at_shoe_3"/>
    <framelinvel name="container_at_shoe_4_vel" objtype="site" objname="container_at_shoe_4"/>
    <!-- Normal force of every contact inside the roller: its sphere site has the
         roller's radius, and a contact point lies half a penetration inside it. -->
    <touch name="roller_1_force" site="roller_1"/>
    <touch name="roller_2_force" site="roller_2"/>
    <touch name="roller_3_force" site="roller_3"/>
    <touch name="roller_4_force" site="roller_4"/>
    <!-- Vertical force of the hoist drive: the drag of the step edge on the rollers. -->
    <actuatorfrc name="hoist_drive_force" actuator="hoist_drive"/>
  </sensor>

  <keyframe>
    <key name="rest" qpos="0 0 0 0 0 0 0 0 0 0 0" qvel="9 0 0 0 0 0 0 0 0 0 0" ctrl="9 0 0 0 0"/>
  </keyframe>
</mujoco>
