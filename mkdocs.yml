site_name: baxter-redundancy
site_description: Kinematic redundancy resolution of 7-DOF arms, with the Rethink Baxter built in
repo_name: baxter-redundancy
strict: true
docs_dir: docs
site_dir: site
exclude_docs: |
  _hooks.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - search.highlight
    - content.code.copy
  palette:
    scheme: default

# Generated pages: the CLI reference (typer's own help), the avoidance benchmark (benchmarks/avoidance.json)
hooks:
  - docs/_hooks.py

markdown_extensions:
  - admonition
  - tables
  - attr_list
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.details
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

extra_javascript:
  - https://cdn.jsdelivr.net/npm/katex@0.16.11/dist/katex.min.js
  - https://cdn.jsdelivr.net/npm/katex@0.16.11/dist/contrib/auto-render.min.js
  - assets/katex.js
extra_css:
  - https://cdn.jsdelivr.net/npm/katex@0.16.11/dist/katex.min.css

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            # the docstrings document related parameters together ("lower, upper: ..."), which
            # griffe's Google parser reports as unknown names: those checks are off, nothing else
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            members_order: source
            heading_level: 2
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts: concepts.md
  - Tutorials:
      - The thesis experiments: tutorials/thesis.md
      - Reactive avoidance: tutorials/avoidance.md
      - Look-ahead avoidance (planning): tutorials/planning.md
      - MuJoCo: tutorials/mujoco.md
      - ROS 1 and a real Baxter: tutorials/ros.md
      - Rethink's SDK with the simulator: tutorials/sdk.md
      - Global manipulability search: tutorials/search.md
      - Inverse kinematics and self-motion: tutorials/ik.md
      - The interactive report: tutorials/report.md
      - Your own arm: tutorials/your-own-arm.md
  - User guide:
      - Exit statuses and output folders: user/exit-status.md
      - Run outcome and what is recorded: user/run-outcome.md
      - What the controller will not command: user/safety.md
  - Reference:
      - The maths: reference/maths.md
      - Configuration keys: reference/config.md
      - Command line: reference/cli.md
      - API:
          - Overview: reference/api/index.md
          - kinematics: reference/api/kinematics.md
          - robots: reference/api/robots.md
          - control: reference/api/control.md
          - geometry: reference/api/geometry.md
          - loop: reference/api/loop.md
          - backends: reference/api/backends.md
          - analysis: reference/api/analysis.md
          - planning: reference/api/planning.md
          - experiments: reference/api/experiments.md
          - report and plots: reference/api/report.md
          - errors and testing: reference/api/errors.md
  - Benchmarks:
      - Overview: benchmarks/index.md
      - The demo: benchmarks/demo.md
      - Kinematics: benchmarks/kinematics.md
      - Control step: benchmarks/control.md
      - Obstacle avoidance: benchmarks/avoidance.md
      - Geometry: benchmarks/geometry.md
      - IK: benchmarks/ik.md
      - MuJoCo: benchmarks/mujoco.md
      - ROS: benchmarks/ros.md
      - Report: benchmarks/report.md
  - Thesis reproduction: thesis.md
  - Certified extrema: certified-extrema.md
  - Design notes: design.md
  - Changelog: changelog.md
