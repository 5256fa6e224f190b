# The suction gripper welded to the UR10's flange. Process it after the arm
# (model instance "ur10", hjb_drake.model.arm.add_ur10_model) is in the plant.
directives:
- add_model:
    name: suction_gripper
    file: package://hjb_drake_models/warehouse/suction_gripper.sdf
- add_weld:
    parent: ur10::tool0
    child: suction_gripper::suction_gripper
