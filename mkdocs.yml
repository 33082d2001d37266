site_name: bvphys
site_description: Simulate, train and analyse stochastic Braitenberg vehicles
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The model: model.md
  - Bring your own vehicle: controllers.md
  - Reliability: reliability.md
  - Tutorials:
      - Reproduce the paper: tutorials/reproduce.md
      - Train a controller: tutorials/train.md
      - Compare controllers: tutorials/compare.md
      - The ladder to the information limit: tutorials/ladder.md
      - RL with Stable-Baselines3: tutorials/rl.md
  - The kernels and the reference: kernels.md
  - Mutation testing: mutation.md
  - API reference:
      - bvphys: reference/bvphys.md
      - Simulation (one state, one step): reference/sim.md
      - Controllers and the model: reference/model.md
      - Learning: reference/learn.md
      - Environments: reference/envs.md
markdown_extensions:
  - admonition
  - pymdownx.highlight
  - pymdownx.superfences
  - toc:
      permalink: true
plugins:
  - search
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
