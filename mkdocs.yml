# The documentation site: `mkdocs build --strict` (CI: .ci/run), from the
# `docs` extra (`pip install -e ".[docs]"`). Why MkDocs: docs/maintainers.md.
site_name: hjb-drake
site_description: The closed-form HJB controller of Prakash, Mohanta and Behera for a UR10, as Drake systems.
docs_dir: docs
site_dir: site
# Pages as files (page.html, not page/index.html): the built site opens from
# disk, with no server.
use_directory_urls: false
strict: true
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
theme:
  name: mkdocs
  # highlight.js comes from a CDN: off, so nothing is fetched at view time.
  highlightjs: false
  navigation_depth: 3
plugins:
  # The search box loads its index with fetch(), which browsers refuse for
  # file:// pages; a built site served over HTTP searches.
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            # Types come from the signatures' annotations; a parameter with
            # none is not an error. A documented parameter the signature
            # does not have is (warn_unknown_params, on by default).
            docstring_options:
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            heading_level: 3
markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
  - pymdownx.snippets:
      base_path: [!relative $config_dir]
      check_paths: true
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Scenarios:
      - Scenarios and obstacles: scenarios.md
      - Targets (fixed, circle, ellipse, waypoints): targets.md
      - Field reference (generated): scenario_schema.md
  - Controllers:
      - Overview: controllers/index.md
      - The paper's law (hjb): controllers/hjb.md
      - hjb_avoid: controllers/hjb_avoid.md
      - hjb_reach: controllers/hjb_reach.md
      - Hybrid reach (hjb_reach + a planner): hybrid.md
      - Baselines: controllers/baselines.md
      - Write your own controller: controllers/your_own.md
      - Conventions and ANTC: conventions.md
  - Benchmarks:
      - Benchmarks: benchmarks.md
      - Results:
          - Packaged scenarios: results/scenarios.md
          - Fig. 2: results/fig2.md
          - Table I: results/table1.md
          - Table I, seed 2025: results/table1_seed2025/table1.md
          - Table I, command stage: results/table1_stage/table1.md
          - Table I, dynamic plant: results/table1_dynamic/table1.md
          - Table I, dynamic, protective stop: results/table1_dynamic_protective/table1.md
          - Avoidance: results/avoidance.md
          - Avoidance, seed 2025: results/avoidance_seed2025/avoidance.md
          - Avoidance, command stage: results/avoidance_stage/avoidance.md
          - Avoidance, stage, seed 2025: results/avoidance_stage_seed2025/avoidance.md
          - Avoidance, dynamic plant: results/avoidance_dynamic/avoidance.md
          - Faults: results/faults.md
          - Faults, paper's law: results/faults_paper_law/faults.md
          - Conveyor: results/conveyor.md
          - The rendered camera: results/camera.md
          - Visual servoing laws, free-flying camera: results/servo.md
          - Scaling: results/scaling.md
          - Clutter, sphere, crossing (reporting seed 12): results/clutter_seed12/summary.md
          - Clutter, sphere, crossing (tuning seed 11): results/clutter_seed11/summary.md
          - The hybrid's planners compared (seed 11): results/clutter_seed11/planners.md
          - Memory over long loops: results/memory.md
  - Warehouse: warehouse.md
  - Robustness: robustness.md
  - Running on a real UR10: real-ur10.md
  - Performance:
      - Performance (generated): performance.md
      - How the figures came about: performance-notes.md
  - Python API: api.md
  - Architecture:
      - How it is built: architecture.md
      - The diagram and the layout: diagram.md
  - For maintainers: maintainers.md
  - Changelog: changelog.md
