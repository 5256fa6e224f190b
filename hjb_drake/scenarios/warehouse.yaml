# Warehouse scenarios (paper section VI), loaded with
# hjb_drake.apps.warehouse.scenario.load_warehouse_scenario("warehouse.yaml", NAME).
# Fields: hjb_drake/apps/warehouse/scenario.py and config.py (and docs/scenario_schema.md).

# What this file holds (hjb-drake pick runs them; no kind: episodes).
kind: warehouse

# Case I: four items among the clutter on the table, into the storage box,
# seen by the eye-to-hand camera (30 Hz, 50 ms late, 2 mm noise).
table_pick:
  description: pick four items from the cluttered table into the box
  scene: table
  duration: 60.0

# Case II: ten items riding the belt at 0.2 m/s, one every 8 s, picked off
# it with the camera's filtered estimate and put in the box on its stand.
conveyor_pick:
  description: pick ten moving items off the conveyor into the box
  scene: conveyor
  duration: 100.0
  conveyor:
    speed: 0.2
    item_rate: 0.125
    max_items: 10
  supervisor:
    # Wait above the belt where items enter the reachable window.
    home: [-0.80, -0.40, 0.25]
