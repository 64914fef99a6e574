<!-- Scene for the hoist: lights, cameras and shaft walls around models/hoist.xml (the default plant).
     Units: SI (m). The walls are visual only (no contact), sized here for the default run;
     hoist_mj.sim.prototype_model builds the same scene in code for any config, sized to its run
     (tests/sim/test_model_export.py holds the two equal). View: python -m mujoco.viewer --mjcf models/scene.xml -->
<mujoco model="hoist scene">
  <include file="hoist.xml"/>

  <statistic center="0 0 6" extent="12"/>

  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="90" elevation="-10"/>
  </visual>

  <asset>
    <texture name="shaft_concrete" type="2d" builtin="flat" rgb1="0.5 0.5 0.48" mark="random" random="0.02"
      markrgb="0.4 0.4 0.4" width="256" height="256"/>
    <material name="shaft_wall" texture="shaft_concrete" texrepeat="2 20"/>
  </asset>

  <worldbody>
    <light name="shaft_light" pos="0 -6 12" dir="0 1 -0.3" directional="false"/>
    <camera name="side" pos="0 -16 4" xyaxes="1 0 0 0 0 1" mode="trackcom"/>
    <camera name="shoe_3_closeup" pos="-1 -2 4" xyaxes="1 0 0 0 0 1" mode="trackcom"/>
    <geom name="shaft_wall_back" type="box" size="1.3 0.05 40.645" pos="0 1.1 36.345" material="shaft_wall"
      contype="0" conaffinity="0"/>
  </worldbody>
</mujoco>
