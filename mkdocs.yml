# The docs site: `make docs` writes the generated pages (docs/build.py), then `mkdocs build --strict`
# renders docs/ into site/ (not checked in). Any warning, a broken link or an unresolved type
# included, fails the build.
site_name: mpc-depth
site_description: Energy-aware model predictive control of an AUV's depth
repo_name: mpc-depth
docs_dir: docs
site_dir: site
strict: true
theme:
  name: readthedocs
  navigation_depth: 3
exclude_docs: |
  *.py
hooks:
  - docs/hooks.py
nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - The command line: commands.md
  - Scenario reference: scenarios.md
  - Vehicles: vehicles.md
  - C export: export.md
  - Outputs reference: outputs.md
  - Findings and tables: findings.md
  - Speed: speed.md
  - Python API: python.md
  - API reference: reference/index.md
  - Working on mpc-depth: development.md
markdown_extensions:
  - toc:
      permalink: true
  - admonition
plugins:
  - search
  - autorefs
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: false
            show_root_toc_entry: false
            show_submodules: false
            members_order: source
            heading_level: 2
            separate_signature: true
            show_signature_annotations: true
            signature_crossrefs: true
            show_if_no_docstring: true
            filters: ["!^_"]
validation:
  omitted_files: info
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
