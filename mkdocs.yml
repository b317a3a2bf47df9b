site_name: jfvbeam
site_description: Geometrically exact finite-volume beams and multibody dynamics in JAX (MBDyn's beam3 element)
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  *.py
  requirements.txt
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - toc.follow
  palette:
    - scheme: default
      toggle: {icon: material/brightness-7, name: Dark mode}
    - scheme: slate
      toggle: {icon: material/brightness-4, name: Light mode}

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]      # README.md and benchmarks/README.md are included from the repo root
      check_paths: true

plugins:
  - search
  - mkdocs-jupyter:
      # notebooks are saved without outputs; JFVBEAM_DOCS_EXECUTE=true runs them (figures)
      execute: !ENV [JFVBEAM_DOCS_EXECUTE, false]
      allow_errors: false
      include: ["notebooks/*.ipynb"]
      include_source: true
      cache_dir: build/mkdocs-jupyter-cache   # build/ is git-ignored
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            extensions:
              - docs/griffe_roles.py
            show_source: false
            show_root_heading: false
            show_root_full_path: true
            show_symbol_type_heading: true
            show_signature_annotations: false
            separate_signature: true
            members_order: source
            merge_init_into_class: true
            filters: ["!^_"]
            show_if_no_docstring: true
            heading_level: 2

nav:
  - Home: index.md
  - Concepts: concepts.md
  - Conventions: conventions.md
  - Section data: section-data.md
  - MBDyn import: mbdyn.md
  - Results and export: results.md
  - Gradients and design: gradients.md
  - Validation and performance:
      - validation.md
      - Benchmarks (full text): benchmarks.md
  - How to cite: cite.md
  - README: readme.md
  - Notebooks:
      - notebooks/01_cantilever_and_buckling.ipynb
      - notebooks/02_flexible_pendulum_and_integrators.ipynb
      - notebooks/03_windmill_ground_resonance.ipynb
      - notebooks/04_helicopter_blade.ipynb
      - notebooks/05_gradients_and_blade_design.ipynb
      - notebooks/06_windmill_stabilisation.ipynb
  - API reference:
      - api/index.md
      - jfvbeam: api/jfvbeam.md
      - jfvbeam.model: api/model.md
      - jfvbeam.sections: api/sections.md
      - jfvbeam.section_data: api/section_data.md
      - jfvbeam.beamdyn: api/beamdyn.md
      - jfvbeam.mbdyn: api/mbdyn.md
      - analyses.static: api/analyses.static.md
      - analyses.dynamic: api/analyses.dynamic.md
      - analyses.modal: api/analyses.modal.md
      - analyses.buckling: api/analyses.buckling.md
      - analyses.campbell: api/analyses.campbell.md
      - analyses.stability: api/analyses.stability.md
      - analyses.random_response: api/analyses.random_response.md
      - analyses.ground_resonance: api/analyses.ground_resonance.md
      - elements.aero: api/elements.aero.md
      - jfvbeam.airfoils: api/airfoils.md
      - jfvbeam.export: api/export.md
      - jfvbeam.plotting: api/plotting.md
      - jfvbeam.sweeps: api/sweeps.md
      - jfvbeam.implicit: api/implicit.md
      - jfvbeam.banded: api/banded.md
      - jfvbeam.programs: api/programs.md
      - jfvbeam.traced: api/traced.md
      - jfvbeam.gather: api/gather.md
      - jfvbeam.rotations: api/rotations.md
      - jfvbeam.timefunctions: api/timefunctions.md
      - examples.windmill: api/examples.windmill.md
      - examples.blade_design: api/examples.blade_design.md
      - examples.windmill_design: api/examples.windmill_design.md
      - examples.helicopter_blade: api/examples.helicopter_blade.md
