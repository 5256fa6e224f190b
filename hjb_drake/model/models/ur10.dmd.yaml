# The UR10, its base frame welded to the world at identity (the world frame
# W is the UR controller's base frame). Every plant of hjb_drake starts from
# this (hjb_drake.model.arm.add_ur10_model).
directives:
- add_model:
    name: ur10
    file: package://hjb_drake_models/ur10.urdf
- add_weld:
    parent: world
    child: ur10::base
