# Warehouse case I (paper section VI): pick from a cluttered table into a box.
# World frame W = the UR10 base frame (z up, base at the origin); the floor is
# 0.75 m below the base. Every object is welded to the world; X_PC places the
# model's link frame (documented in each model file). The arm faces -x.
directives:
- add_model:
    name: table
    file: package://hjb_drake_models/warehouse/table.sdf
- add_weld:
    parent: world
    child: table::table
    X_PC:
      translation: [-0.75, 0.0, 0.0]
# The storage box stands on the table, on the arm's right (-y).
- add_model:
    name: storage_box
    file: package://hjb_drake_models/warehouse/storage_box.sdf
- add_weld:
    parent: world
    child: storage_box::storage_box
    X_PC:
      translation: [-0.75, -0.30, 0.0]
# Clutter on the table: fixed obstacles among the items to pick.
- add_model:
    name: clutter_box
    file: package://hjb_drake_models/warehouse/clutter_box.sdf
- add_weld:
    parent: world
    child: clutter_box::clutter_box
    X_PC:
      translation: [-0.62, 0.12, 0.0]
      rotation: !Rpy { deg: [0.0, 0.0, 30.0] }
- add_model:
    name: clutter_cylinder
    file: package://hjb_drake_models/warehouse/clutter_cylinder.sdf
- add_weld:
    parent: world
    child: clutter_cylinder::clutter_cylinder
    X_PC:
      translation: [-0.90, 0.30, 0.0]
# A post (camera mast) beyond the table's far edge.
- add_model:
    name: post
    file: package://hjb_drake_models/warehouse/post.sdf
- add_weld:
    parent: world
    child: post::post
    X_PC:
      translation: [-1.15, 0.0, -0.75]
