site_name: polypat
site_description: Polyhedral patterns on freeform surfaces
docs_dir: docs
strict: true
validation:
  # a page not (yet) in the nav is still built and linkable (tests/test_docs.py checks every page
  # is built); broken links, anchors and references fail the strict build
  omitted_files: info
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true
            heading_level: 2
nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - Guides:
      - Reference surfaces: guide/surfaces.md
      - Your own mesh: guide/your-own-mesh.md
      - Base meshes: guide/bases.md
      - Patterns: guide/patterns.md
      - Strips and symmetries: guide/strips-and-symmetries.md
      - Symmetry: guide/symmetry.md
      - Optimization: guide/optimization.md
      - Deviation band: guide/deviation-band.md
      - Checking a result: guide/metrics.md
      - Quality gate: guide/quality-gate.md
      - Panels: guide/panels.md
      - Pictures: guide/rendering.md
      - The viewer: guide/viewer.md
      - Pipelines: guide/pipelines.md
      - Samples: guide/samples.md
      - Theory tools: guide/analysis.md
      - Exact lifts: guide/lifts.md
      - Inputs and safety: guide/inputs-and-safety.md
      - Batches and safety: guide/batches-and-safety.md
      - Rhino and glTF: guide/rhino-and-gltf.md
  - The method: method.md
  - Formats and USD schema: formats.md
  - Batches and Dask: batches.md
  - Writing a plugin: plugins.md
  - Troubleshooting: troubleshooting.md
  - Dependencies: dependencies.md
  - Reference:
      - Public API: reference/api.md
      - Modules: reference/modules.md
