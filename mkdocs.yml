site_name: bvphys
site_description: Simulate, train and analyse stochastic Braitenberg vehicles
docs_dir: docs
strict: true
exclude_docs: |
  gen_pages.py
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Concepts:
      - The model: model.md
      - The backends: backends.md
      - Bring your own vehicle: controllers.md
      - The ladder to the information limit: research/ladder.md
      - "Swarms: vehicles that meet": swarms.md
  - Tutorials:
      - Reproduce the paper: tutorials/reproduce.md
      - Train a controller: tutorials/train.md
      - Compare controllers: tutorials/compare.md
      - Climb the ladder: tutorials/ladder.md
      - RL with Stable-Baselines3: tutorials/rl.md
  - Reference:
      - Command line (every option): cli.md
      - The commands in practice: commands.md
      - Scenario files: scenarios.md
      - Scenario files (every key): scenario-files.md
      - What a run writes: outputs.md
      - API:
          - Every export: reference/api.md
          - bvphys: reference/bvphys.md
          - Simulation (one state, one step): reference/sim.md
          - Controllers and the model: reference/model.md
          - Learning: reference/learn.md
          - Environments: reference/envs.md
          - Analysis and scenarios: reference/analysis.md
  - Research:
      - The paper reproduced: research/paper.md
      - Learning: research/learning.md
      - The frontier of any F(s): research/frontier.md
      - The clipping gap: research/clipping-gap.md
      - Beyond the paper: research/beyond.md
      - Methods on equal budgets: research/methods.md
      - Swarms measured: research/swarms.md
  - Gymnasium and Stable-Baselines3: gymnasium.md
  - Performance: performance.md
  - Reliability: reliability.md
  - Contributing:
      - Development: contributing.md
      - The kernels and the reference: kernels.md
      - Mutation testing: mutation.md
markdown_extensions:
  - admonition
  - pymdownx.highlight
  - pymdownx.superfences
  - toc:
      permalink: true
plugins:
  - search
  - gen-files:
      scripts:
        - docs/gen_pages.py
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            members_order: source
            show_if_no_docstring: false
            filters: ["!^_"]
