# The documentation site: `pip install ".[docs]" && mkdocs build --strict` writes it to site/.
# The gallery notebooks (docs/gallery/*.py, jupytext percent format) are executed by every
# build; a cell that raises fails the build (allow_errors: false).
site_name: nanorotor
site_description: >-
  Rotational dynamics of optically levitated nanodumbbells under parametric feedback cooling
  (Seberson & Robicheaux, PRA 99, 013821)
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

nav:
  - Getting started: index.md
  - Gallery:
      - gallery/index.md
      - Cooling the paper's dumbbell: gallery/cooling_dumbbell.py
      - One trajectory, early and late: gallery/single_trajectory.py
      - An asymmetric trimer: gallery/trimer.py
      - A sweep and its heat map: gallery/sweep_heatmap.py
      - Spectrum against small-angle theory: gallery/spectrum.py
      - Detector signals: gallery/detection_signals.py
      - Cooling towards the ground state: gallery/measured_cooling.py
  - Physics: physics.md
  - Reproduction of the paper: reproduction.md
  - The fast integrator: integrator.md
  - Noise: noise.md
  - Detection: detection.md
  - Bodies from their geometry: bodies.md
  - The general rigid body: rigid_body.md
  - Small-angle model: small_angle.md
  - Libration modes in phonons: modes.md
  - Measurement and feedback: feedback.md
  - Outputs: outputs.md
  - Plotting results: plotting.md
  - Reliability: reliability.md
  - Sweeps and clusters: cluster.md
  - Performance: performance.md
  - Architecture: architecture.md
  - API reference: api.md

exclude_docs: |
  hooks.py
  griffe_roles.py

not_in_nav: |
  figures/summary_full_run.md

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

plugins:
  - search
  - mkdocs-jupyter:
      include: ["gallery/*.py"]
      execute: true
      allow_errors: false
      # every build runs every notebook against the code as it is now
      cache: false
      include_source: true
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            extensions:
              - docs/griffe_roles.py:SphinxRoles
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            heading_level: 3
            merge_init_into_class: true

hooks:
  - docs/hooks.py
