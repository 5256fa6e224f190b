<?xml version="1.0"?>
<package format="2">
  <name>hjb_drake_models</name>
  <version>0.1.0</version>
  <description>
    Models used by hjb_drake: a UR10 arm described in URDF from the
    published UR10 Denavit-Hartenberg parameters, with primitive collision
    geometry (package://hjb_drake_models/ur10.urdf); a suction gripper for its
    tool0; and the warehouse scenes (a cluttered table with a storage box, a
    conveyor belt) as model directives over SDFormat objects in warehouse/.
  </description>
  <maintainer email="hjb_drake@example.com">hjb_drake developers</maintainer>
  <license>BSD-3-Clause</license>
  <export>
  </export>
</package>
