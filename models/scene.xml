<!--
  Viewing scene for the ICSI pipette (Menagerie style: the scene holds lights, cameras and the
  surroundings; the pipette model is attached into it by models/scene.py with MjSpec.attach).

  Units are the model's scaled units (length unit = L, the drawn-tip length, 1.1 mm for the paper's
  geometry). Frame: world +x = the pipette axis (base of the drawn tip at x = 0, tip at x = 1),
  world +y = the lateral direction of the vibration, +z = up (the microscope looks down -z).
  Everything here is visual: contype/conaffinity 0, no joints, no mass; it never enters a
  simulation (sim/ runs the bare pipette model).

  scene.py adds, per case: the shoulder (tapered tube on the holder), the oocyte and zona
  (indented by the tip when the membrane is in contact), and the pipette tip's colours.
-->
<mujoco model="icsi_scene">
  <compiler angle="degree"/>
  <statistic center="0.6 0 0" extent="1.2"/>

  <visual>
    <global offwidth="1280" offheight="720" azimuth="-90" elevation="-60" fovy="30"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.45 0.45 0.45" specular="0.1 0.1 0.1"/>
    <quality shadowsize="2048" offsamples="2"/>
    <map znear="0.01" zfar="40"/>
    <rgba haze="0.08 0.12 0.18 1"/>
  </visual>

  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
    </default>
  </default>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.22 0.30 0.40" rgb2="0.02 0.03 0.05"
             width="512" height="3072"/>
    <!-- dish bottom: one grid cell = 0.1 L (110 um for the paper's tip) -->
    <texture name="dish" type="2d" builtin="checker" mark="edge" rgb1="0.19 0.24 0.30"
             rgb2="0.17 0.22 0.28" markrgb="0.30 0.37 0.44" width="200" height="200"/>
    <material name="dish" texture="dish" texuniform="true" texrepeat="5 5" reflectance="0.05"/>
    <material name="medium" rgba="0.45 0.70 0.90 0.10" specular="0.2" shininess="0.3"/>
    <material name="holding_glass" rgba="0.78 0.90 0.95 0.55" specular="0.6" shininess="0.8"/>
    <material name="glass" rgba="0.60 0.84 0.92 1" specular="0.7" shininess="0.9" reflectance="0.1"/>
    <material name="mercury" rgba="0.38 0.40 0.44 1" specular="1" shininess="1" reflectance="0.3"/>
    <material name="oolemma" rgba="0.93 0.78 0.62 0.75" specular="0.2" shininess="0.2"/>
    <material name="zona" rgba="0.85 0.88 0.80 0.22" specular="0.1"/>
  </asset>

  <worldbody>
    <light name="key" pos="0.5 -1.5 3" dir="0 0.45 -1" directional="true" diffuse="0.6 0.6 0.6"
           specular="0.2 0.2 0.2" castshadow="false"/>
    <light name="fill" pos="0.5 2 2" dir="0 -0.7 -1" directional="true" diffuse="0.25 0.25 0.3"
           specular="0 0 0" castshadow="false"/>

    <!-- the culture dish and the drop of medium around the tip (shown only for cases in liquid) -->
    <geom name="dish" class="visual" type="plane" pos="0.6 0 -0.35" size="3 3 0.05" material="dish"/>
    <geom name="medium" class="visual" type="box" pos="0.85 0 -0.075" size="1.25 0.7 0.275"
          material="medium"/>

    <!-- where models/scene.py attaches the pipette model (its frame is set from the model) -->
    <frame name="pipette_mount" pos="0 0 0"/>

    <!-- named cameras; the microscope view is orthographic so the scale bar is exact -->
    <camera name="microscope" mode="fixed" projection="orthographic" fovy="0.86" pos="0.48 0 2"
            xyaxes="1 0 0 0 1 0"/>
    <camera name="tip" mode="fixed" projection="orthographic" fovy="0.26" pos="0.95 0 2"
            xyaxes="1 0 0 0 1 0"/>
    <camera name="oblique" mode="fixed" fovy="38" pos="-0.15 -1.35 0.85"
            xyaxes="0.8686 -0.4954 0 0.2420 0.4243 0.8726"/>
  </worldbody>
</mujoco>
