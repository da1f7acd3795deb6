# The documentation site: `pip install -e '.[docs]'`, then `mkdocs build --strict` (into site/)
# or `mkdocs serve`. The CLI reference and the gallery page are generated at build time by
# docs/hooks.py; the gallery pictures by `python docs/make_gallery.py`.
site_name: lineart
site_description: Exact vector line art from 3D triangle meshes
repo_name: lineart
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  font: false                 # no Google fonts: the build and the site use no network
  features:
    - navigation.sections
    - content.code.copy
  palette:
    - scheme: default
      primary: blue grey

exclude_docs: |
  *.py
  __pycache__/

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn

hooks:
  - docs/hooks.py

extra_css:
  - stylesheets/extra.css

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: google
            show_root_heading: true
            show_root_full_path: false
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
            extensions:
              - docs/griffe_roles.py

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Gallery: gallery.md
  - Guide:
      - Camera convention: camera.md
      - Tones and hatching: tones.md
      - Line styles: styles.md
      - Smooth contours and more: curves.md
      - Pen plotters: plotting.md
      - PDF, DXF and G-code: outputs.md
      - Batch rendering: batch.md
      - Preview and comparison: compare.md
      - Studio (live, in the browser): studio.md
      - Bad and messy input: robustness.md
      - Speed and memory: performance.md
      - How it works: how-it-works.md
      - Architecture: architecture.md
  - Reference:
      - Command line: cli.md
      - Python API: python-api.md
