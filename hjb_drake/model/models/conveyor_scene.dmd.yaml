# Warehouse case II (paper section VI): pick moving items off a conveyor.
# World frame W = the UR10 base frame (z up, base at the origin); the floor is
# 0.75 m below the base. Every object is welded to the world; X_PC places the
# model's link frame (documented in each model file). The belt runs along +y
# at x = -0.80 (its link x axis turned onto W's y): from y = -1.0 to 1.0, top
# surface at z = 0 (hjb_drake.apps.warehouse.config.ConveyorConfig's defaults).
directives:
- add_model:
    name: conveyor
    file: package://hjb_drake_models/warehouse/conveyor.sdf
- add_weld:
    parent: world
    child: conveyor::conveyor
    X_PC:
      translation: [-0.80, 0.0, 0.0]
      rotation: !Rpy { deg: [0.0, 0.0, 90.0] }
# The storage box on its stand, downstream and beside the arm (+y).
- add_model:
    name: stand
    file: package://hjb_drake_models/warehouse/stand.sdf
- add_weld:
    parent: world
    child: stand::stand
    X_PC:
      translation: [-0.15, 0.80, 0.0]
- add_model:
    name: storage_box
    file: package://hjb_drake_models/warehouse/storage_box.sdf
- add_weld:
    parent: world
    child: storage_box::storage_box
    X_PC:
      translation: [-0.15, 0.80, 0.0]
# The eye-to-hand camera's mast on the far side of the belt: a fixed obstacle.
- add_model:
    name: post
    file: package://hjb_drake_models/warehouse/post.sdf
- add_weld:
    parent: world
    child: post::post
    X_PC:
      translation: [-1.15, 0.0, -0.75]
