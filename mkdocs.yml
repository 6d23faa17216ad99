site_name: grasp_cell
site_description: A MuJoCo workcell replaying the eye-hand system of "Learning to Grasp Using Visual Information"
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
hooks:
  - scripts/docs_hooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Reproducing the paper: reproducing.md
  - Sensitivity to the cell's constants: sensitivity.md
  - Tutorials:
      - Your own objects and datasets: tutorials/objects.md
      - Your own policy: tutorials/policy.md
      - The Gymnasium env with a learner: tutorials/gym.md
      - Realism and the vision study: tutorials/realism.md
      - Generalisation to new objects: tutorials/generalize.md
      - A Ray cluster: tutorials/ray.md
      - The warp engine: tutorials/warp.md
  - Reference:
      - Command line: cli.md
      - Python API: api.md
      - Entry points, scripts, outputs: usage.md
      - Architecture: architecture.md
      - Objects: objects.md
      - The section 2 study: features.md
      - Parameters: parameters.md
      - Camera realism: realism.md
      - Benchmarking a policy: policy-benchmark.md
  - Benchmarks: benchmarks.md
