site_name: aero2-twin
site_description: A MuJoCo digital twin of the Quanser Aero 2 with robust controllers in MuJoCo's control callback
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - toc.follow

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences:
      custom_fences:
        - name: mermaid
          class: mermaid
          format: !!python/name:pymdownx.superfences.fence_code_format

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Using the twin:
      - Command line: cli.md
      - Scenario format: scenario-format.md
      - Robustness and signals: robustness-and-signals.md
      - The Park, Kim & Suk study: park-kim-suk-study.md
      - The four-wing MAV: fwmav.md
      - Environments: environments.md
      - Calibration: calibration.md
  - Reference:
      - Log format: log-format.md
      - Model: model.md
      - Architecture: architecture.md
      - Performance: performance.md
      - Trust: trust.md
