# The user guide: `mkdocs build --strict` (test/core/test_docs.py builds it so, in a temporary
# directory). The command-line reference page is generated from the argparse parsers at build
# time by the hook below; docs/ holds no copy of it.
site_name: tether_capture
site_description: Tethered planetary capture, reproduced, and a ROS 2 simulation node suite
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
hooks:
  - mkdocs_hooks.py
validation:
  omitted_files: warn     # a page left out of the nav fails the strict build
  not_found: warn         # a link to a page or file that is not there fails it
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn           # so does a link to a heading that is not there
markdown_extensions:
  - toc:
      permalink: true
  - admonition
  - tables
nav:
  - Home: index.md
  - Getting started: getting_started.md
  - Using it:
      - The command line: command_line.md
      - Command-line reference: reference/cli.md
      - The node suite and outside controllers: node_suite.md
      - "Interfaces: topics, QoS, lockstep": interfaces.md
      - Scenario parameters: scenarios.md
      - Simulation control: simulation_control.md
      - Bags, replay and the live view: bags.md
      - "The analyses: search, maps, control, Monte Carlo": analyses.md
      - "Controller campaigns: dispersions and faults through the suite": campaigns.md
  - The physics:
      - Reproducing the paper: reproducing.md
      - The report: report/report.md
      - Beyond the paper: beyond_the_paper.md
  - Quality:
      - Performance: performance.md
      - Speed history: speed_history.md
      - Reliability: reliability.md
  - Contributing:
      - Architecture: architecture.md
      - Extending it: extending.md
