# Warehouse scenarios (paper section VI), loaded with
# hjb_drake.apps.warehouse.scenario.load_warehouse_scenario("warehouse.yaml", NAME).
# Fields: hjb_drake/apps/warehouse/scenario.py and config.py (and docs/scenario_schema.md).

# What this file holds (hjb-drake pick runs them; no kind: episodes).
kind: warehouse

# Case I: four items among the clutter on the table, into the storage box,
# seen by the rendered eye-to-hand camera (Drake's RgbdSensor, 320x240 at
# 15 Hz, 50 ms late; the item found by its colour, placed by the depth
# image). The arm hides the item in the last centimetres of the descent:
# the filter coasts through it (a static item: exactly), so the estimate
# is stale only after 2 s without a frame (the descent takes 1-1.5 s).
# The items are at rest: the filter's model is constant position (no
# velocity, which it would otherwise learn from the last frames before the
# arm hides the item and coast on: 6-9 mm of drift in the descent, measured
# on docs/results/camera.md's runs).
table_pick:
  description: pick four items from the cluttered table into the box
  scene: table
  duration: 60.0
  camera_kind: rendered
  estimator:
    stale_timeout: 2.0
    initial_velocity_std: 0.0
    acceleration_noise_std: 0.0

# Case II: ten items riding the belt at 0.2 m/s, one every 8 s, picked off
# it with the rendered camera's filtered estimate and put in the box on its
# stand (the filter coasts on the belt's speed while the arm hides the item).
conveyor_pick:
  description: pick ten moving items off the conveyor into the box
  scene: conveyor
  duration: 100.0
  camera_kind: rendered
  estimator:
    stale_timeout: 2.0
  conveyor:
    speed: 0.2
    item_rate: 0.125
    max_items: 10
  supervisor:
    # Wait above the belt where items enter the reachable window.
    home: [-0.80, -0.40, 0.25]
