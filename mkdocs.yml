# The documentation site: `make docs` (mkdocs build --strict: any warning fails the build).
site_name: micropatterns
site_description: Colour-mapped noise vector fields, filtered at any distance
docs_dir: docs
site_dir: out/site
strict: true
use_directory_urls: false
theme:
  name: mkdocs
  navigation_depth: 3
nav:
  - Home: index.md
  - User guide: guide.md
  - Command line: cli.md
  - The viewer: viewer.md
  - Engine integration: engine.md
  - How it works: how-it-works.md
  - Architecture and measurements: architecture.md
  - The real-time estimator: realtime.md
  - The authors' demo as a baseline: authors-baseline.md
  - Correlated colour filter: correlated.md
  - Phasor noise: phasor.md
  - Normal-map filtering (shading): shading.md
  - Python API: api.md
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
validation:
  omitted_files: info
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            members_order: source
            heading_level: 2
            merge_init_into_class: true
            show_if_no_docstring: false
            filters: ["!^_"]
