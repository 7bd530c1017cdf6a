<mujoco>
  <body name="thigh" pos="0.2 0 -0.05" euler="0 0 90">
    <joint name="hip" type="hinge" axis="1 0 0" pos="0 0 0.02" range="-45 45"/>
    <geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.04"/>
    <body name="shin" pos="0 0 -0.3">
      <joint name="knee" class="knee"/>
      <geom type="cylinder" size="0.03 0.12" pos="0 0 -0.12"/>
    </body>
  </body>
</mujoco>
