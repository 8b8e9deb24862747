<mujoco model="octapod">
  <compiler angle="radian" inertiafromgeom="false" fusestatic="true"/>
  <option gravity="0 0 -9.81"/>
  <asset>
    <material name="base" rgba="0.35 0.35 0.38 1"/>
    <material name="platform" rgba="0.75 0.75 0.78 1"/>
    <material name="cylinder" rgba="0.15 0.35 0.65 1"/>
    <material name="piston" rgba="0.85 0.85 0.85 1"/>
    <material name="redundant" rgba="0.80 0.35 0.10 1"/>
  </asset>
  <worldbody>
    <body name="base" pos="0 0 0">
      <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
      <geom type="cylinder" size="0.4159438787904386 0.01" pos="0 0 -0.01" material="base" contype="0" conaffinity="0"/>
      <body name="platform" pos="0 0 0.4907" quat="1.0 0 0 0">
        <freejoint name="platform_free"/>
        <inertial pos="0 0 0.02" mass="20.0" diaginertia="0.45 0.45 0.85"/>
        <geom type="cylinder" size="0.24148848668426376 0.01" pos="0 0 -0.01" material="platform" contype="0" conaffinity="0"/>
      </body>
      <body name="leg1_cross" pos="0.0466 0.3668 0" quat="0.969248687859251 0.22113302721284642 0.10526352062328441 0.024015757010639315">
        <joint name="leg1_u1" type="hinge" axis="1 0 0"/>
        <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
        <frame>
          <body name="leg1_ballast">
            <inertial pos="0 0 0" mass="1e-14" diaginertia="1e-14 1e-14 1e-14"/>
          </body>
        </frame>
        <body name="leg1_cylinder">
          <joint name="leg1_u2" type="hinge" axis="0 1 0"/>
          <inertial pos="0 0 0.24" mass="5.0" diaginertia="0.12 0.12 0.004"/>
          <geom type="cylinder" size="0.025 0.14178" pos="0 0 0.14178" material="cylinder" contype="0" conaffinity="0"/>
          <body name="leg1_piston" pos="0 0 0.5575885759231443">
            <joint name="leg1_actuator" type="slide" axis="0 0 1" range="-0.08498857592314424 0.0850114240768558"/>
            <inertial pos="0 0 -0.1" mass="2.0" diaginertia="0.02 0.02 0.0004"/>
            <geom type="cylinder" size="0.012 0.18952000000000005" pos="0 0 -0.18952000000000005" material="piston" contype="0" conaffinity="0"/>
          </body>
        </body>
      </body>
      <body name="leg2_cross" pos="0.341 -0.1431 0" quat="0.9691486371636342 -0.20885859751710253 -0.127940546700593 0.027572120647728335">
        <joint name="leg2_u1" type="hinge" axis="1 0 0"/>
        <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
        <frame>
          <body name="leg2_ballast">
            <inertial pos="0 0 0" mass="1e-14" diaginertia="1e-14 1e-14 1e-14"/>
          </body>
        </frame>
        <body name="leg2_cylinder">
          <joint name="leg2_u2" type="hinge" axis="0 1 0"/>
          <inertial pos="0 0 0.24" mass="5.0" diaginertia="0.12 0.12 0.004"/>
          <geom type="cylinder" size="0.025 0.14178" pos="0 0 0.14178" material="cylinder" contype="0" conaffinity="0"/>
          <body name="leg2_piston" pos="0 0 0.5576018471992359">
            <joint name="leg2_actuator" type="slide" axis="0 0 1" range="-0.08500184719923587 0.08499815280076417"/>
            <inertial pos="0 0 -0.1" mass="2.0" diaginertia="0.02 0.02 0.0004"/>
            <geom type="cylinder" size="0.012 0.18952000000000005" pos="0 0 -0.18952000000000005" material="piston" contype="0" conaffinity="0"/>
          </body>
        </body>
      </body>
      <body name="leg3_cross" pos="0.2944 -0.2338 0" quat="0.6892602483176163 -0.18797602548079026 -0.15786168024298336 0.6816634168300697">
        <joint name="leg3_u1" type="hinge" axis="1 0 0"/>
        <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
        <frame>
          <body name="leg3_ballast">
            <inertial pos="0 0 0" mass="1e-14" diaginertia="1e-14 1e-14 1e-14"/>
          </body>
        </frame>
        <body name="leg3_cylinder">
          <joint name="leg3_u2" type="hinge" axis="0 1 0"/>
          <inertial pos="0 0 0.24" mass="5.0" diaginertia="0.12 0.12 0.004"/>
          <geom type="cylinder" size="0.025 0.14178" pos="0 0 0.14178" material="cylinder" contype="0" conaffinity="0"/>
          <body name="leg3_piston" pos="0 0 0.5579373620757083">
            <joint name="leg3_actuator" type="slide" axis="0 0 1" range="-0.0853373620757083 0.08466263792429174"/>
            <inertial pos="0 0 -0.1" mass="2.0" diaginertia="0.02 0.02 0.0004"/>
            <geom type="cylinder" size="0.012 0.18952000000000005" pos="0 0 -0.18952000000000005" material="piston" contype="0" conaffinity="0"/>
          </body>
        </body>
      </body>
      <body name="leg4_cross" pos="-0.2944 -0.2338 0" quat="0.6816634168300697 0.15786168024298336 0.18797602548079023 0.6892602483176163">
        <joint name="leg4_u1" type="hinge" axis="1 0 0"/>
        <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
        <frame>
          <body name="leg4_ballast">
            <inertial pos="0 0 0" mass="1e-14" diaginertia="1e-14 1e-14 1e-14"/>
          </body>
        </frame>
        <body name="leg4_cylinder">
          <joint name="leg4_u2" type="hinge" axis="0 1 0"/>
          <inertial pos="0 0 0.24" mass="5.0" diaginertia="0.12 0.12 0.004"/>
          <geom type="cylinder" size="0.025 0.14178" pos="0 0 0.14178" material="cylinder" contype="0" conaffinity="0"/>
          <body name="leg4_piston" pos="0 0 0.5579373620757083">
            <joint name="leg4_actuator" type="slide" axis="0 0 1" range="-0.0853373620757083 0.08466263792429174"/>
            <inertial pos="0 0 -0.1" mass="2.0" diaginertia="0.02 0.02 0.0004"/>
            <geom type="cylinder" size="0.012 0.18952000000000005" pos="0 0 -0.18952000000000005" material="piston" contype="0" conaffinity="0"/>
          </body>
        </body>
      </body>
      <body name="leg5_cross" pos="-0.341 -0.1431 0" quat="0.9691486371636342 -0.20885859751710253 0.127940546700593 -0.027572120647728335">
        <joint name="leg5_u1" type="hinge" axis="1 0 0"/>
        <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
        <frame>
          <body name="leg5_ballast">
            <inertial pos="0 0 0" mass="1e-14" diaginertia="1e-14 1e-14 1e-14"/>
          </body>
        </frame>
        <body name="leg5_cylinder">
          <joint name="leg5_u2" type="hinge" axis="0 1 0"/>
          <inertial pos="0 0 0.24" mass="5.0" diaginertia="0.12 0.12 0.004"/>
          <geom type="cylinder" size="0.025 0.14178" pos="0 0 0.14178" material="cylinder" contype="0" conaffinity="0"/>
          <body name="leg5_piston" pos="0 0 0.5576018471992359">
            <joint name="leg5_actuator" type="slide" axis="0 0 1" range="-0.08500184719923587 0.08499815280076417"/>
            <inertial pos="0 0 -0.1" mass="2.0" diaginertia="0.02 0.02 0.0004"/>
            <geom type="cylinder" size="0.012 0.18952000000000005" pos="0 0 -0.18952000000000005" material="piston" contype="0" conaffinity="0"/>
          </body>
        </body>
      </body>
      <body name="leg6_cross" pos="-0.0466 0.3668 0" quat="0.969248687859251 0.22113302721284642 -0.10526352062328441 -0.024015757010639315">
        <joint name="leg6_u1" type="hinge" axis="1 0 0"/>
        <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
        <frame>
          <body name="leg6_ballast">
            <inertial pos="0 0 0" mass="1e-14" diaginertia="1e-14 1e-14 1e-14"/>
          </body>
        </frame>
        <body name="leg6_cylinder">
          <joint name="leg6_u2" type="hinge" axis="0 1 0"/>
          <inertial pos="0 0 0.24" mass="5.0" diaginertia="0.12 0.12 0.004"/>
          <geom type="cylinder" size="0.025 0.14178" pos="0 0 0.14178" material="cylinder" contype="0" conaffinity="0"/>
          <body name="leg6_piston" pos="0 0 0.5575885759231443">
            <joint name="leg6_actuator" type="slide" axis="0 0 1" range="-0.08498857592314424 0.0850114240768558"/>
            <inertial pos="0 0 -0.1" mass="2.0" diaginertia="0.02 0.02 0.0004"/>
            <geom type="cylinder" size="0.012 0.18952000000000005" pos="0 0 -0.18952000000000005" material="piston" contype="0" conaffinity="0"/>
          </body>
        </body>
      </body>
      <body name="leg7_cross" pos="-0.049141625948 -0.126077509854 -0.38245695235099997" quat="0.9998847808755443 -0.01499305314228938 0.002373197127146097 -3.558557078273877e-05">
        <joint name="leg7_u1" type="hinge" axis="1 0 0"/>
        <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
        <frame>
          <body name="leg7_ballast">
            <inertial pos="0 0 0" mass="1e-14" diaginertia="1e-14 1e-14 1e-14"/>
          </body>
        </frame>
        <body name="leg7_cylinder">
          <joint name="leg7_u2" type="hinge" axis="0 1 0"/>
          <inertial pos="0 0 0.24" mass="5.0" diaginertia="0.12 0.12 0.004"/>
          <geom type="cylinder" size="0.025 0.24" pos="0 0 0.24" material="redundant" contype="0" conaffinity="0"/>
          <body name="leg7_piston" pos="0 0 0.8148236919855323">
            <joint name="leg7_actuator" type="slide" axis="0 0 1" range="-0.014823691985532239 0.2851763080144678"/>
            <inertial pos="0 0 -0.1" mass="2.0" diaginertia="0.02 0.02 0.0004"/>
            <geom type="cylinder" size="0.012 0.32000000000000006" pos="0 0 -0.32000000000000006" material="piston" contype="0" conaffinity="0"/>
          </body>
        </body>
      </body>
      <body name="leg8_cross" pos="0.034454448414 0.109864443528 -0.599578203968" quat="0.9999873654156739 0.0041489910661137285 0.002838087999686184 1.177535053220183e-05">
        <joint name="leg8_u1" type="hinge" axis="1 0 0"/>
        <inertial pos="0 0 0" mass="0" diaginertia="0 0 0"/>
        <frame>
          <body name="leg8_ballast">
            <inertial pos="0 0 0" mass="1e-14" diaginertia="1e-14 1e-14 1e-14"/>
          </body>
        </frame>
        <body name="leg8_cylinder">
          <joint name="leg8_u2" type="hinge" axis="0 1 0"/>
          <inertial pos="0 0 0.24" mass="5.0" diaginertia="0.12 0.12 0.004"/>
          <geom type="cylinder" size="0.025 0.24" pos="0 0 0.24" material="redundant" contype="0" conaffinity="0"/>
          <body name="leg8_piston" pos="0 0 1.0137655591139787">
            <joint name="leg8_actuator" type="slide" axis="0 0 1" range="-0.21376555911397865 0.08623444088602139"/>
            <inertial pos="0 0 -0.1" mass="2.0" diaginertia="0.02 0.02 0.0004"/>
            <geom type="cylinder" size="0.012 0.32000000000000006" pos="0 0 -0.32000000000000006" material="piston" contype="0" conaffinity="0"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <connect name="leg1" body1="leg1_piston" body2="platform" anchor="0 0 0"/>
    <connect name="leg2" body1="leg2_piston" body2="platform" anchor="0 0 0"/>
    <connect name="leg3" body1="leg3_piston" body2="platform" anchor="0 0 0"/>
    <connect name="leg4" body1="leg4_piston" body2="platform" anchor="0 0 0"/>
    <connect name="leg5" body1="leg5_piston" body2="platform" anchor="0 0 0"/>
    <connect name="leg6" body1="leg6_piston" body2="platform" anchor="0 0 0"/>
    <connect name="leg7" body1="leg7_piston" body2="platform" anchor="0 0 0"/>
    <connect name="leg8" body1="leg8_piston" body2="platform" anchor="0 0 0"/>
  </equality>
</mujoco>
