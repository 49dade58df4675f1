site_name: cooppin
site_description: >-
  Cooperative manipulation on Pinocchio: several robot arms rigidly carrying one
  payload, simulated and controlled (linear/nonlinear PID, Chebyshev NN).
copyright: >-
  cooppin developers, BSD-3-Clause. Equations are rendered by MathJax 3.2.2
  (Apache-2.0), served with this site.
docs_dir: docs
strict: true
validation:
  anchors: warn        # a broken #anchor fails the strict build
  unrecognized_links: warn
exclude_docs: |
  /_griffe/

nav:
  - Getting started: index.md
  - Design: design.md
  - Reproduce the paper: reproduce.md
  - Write a controller: custom-controller.md
  - Classic baselines: baselines.md
  - Bring your own arm: own-arm.md
  - Scenario files: scenarios.md
  - The run record: run-record.md
  - Studies of many runs: studies.md
  - The benchmark: benchmark.md
  - Stability conditions: stability.md
  - Digital control: digital.md
  - Speed: speed.md
  - Notebooks:
      - Reproduce the paper: notebooks/reproduce-the-paper.ipynb
      - Write a controller: notebooks/write-a-controller.ipynb
      - Bring your own arm: notebooks/bring-an-arm.ipynb
      - Run a study: notebooks/run-a-study.ipynb
  - API reference: api.md

theme:
  name: material
  font: false            # system fonts: the site loads nothing from a CDN
  features:
    - content.code.copy
    - navigation.footer
    - toc.follow
  palette:
    - scheme: default
      primary: indigo
      toggle:
        icon: material/brightness-7
        name: Dark mode
    - scheme: slate
      primary: indigo
      toggle:
        icon: material/brightness-4
        name: Light mode

markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - footnotes
  - tables
  - toc:
      permalink: true
      toc_depth: 3       # the API page lists its members, not every method
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.details
  - pymdownx.highlight:
      anchor_linenums: true
  - pymdownx.inlinehilite
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path:
        - !relative $config_dir
      check_paths: true

extra_javascript:
  - javascripts/mathjax-config.js
  - javascripts/tex-svg.js

plugins:
  - search
  - mkdocs-jupyter:      # docs/notebooks/*.ipynb, stored without outputs; tests/test_notebooks.py runs them
      execute: false
      include_source: true
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            extensions:
              - docs/_griffe/sphinx_roles.py:SphinxRoles
            docstring_style: google
            docstring_options:
              ignore_init_summary: true
              warn_unknown_params: false
              warn_missing_types: false
            filters: public
            members_order: [__all__, source]
            show_submodules: false
            show_root_heading: true
            show_root_full_path: false
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            show_if_no_docstring: true
            heading_level: 2
            summary:
              attributes: true
              classes: true
              functions: true
              modules: false

watch:
  - cooppin
