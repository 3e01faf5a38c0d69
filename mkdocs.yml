# The docs site: `mkdocs build --strict` (scripts/test.sh builds it; warnings, broken links
# included, fail the build). Requirements pinned in docs/requirements.txt.
site_name: linefollow
site_description: A simulator for vision-based line following, with gymnasium environments
docs_dir: docs
strict: true
# the training runs' raw result tables: built and linkable, not in the navigation
not_in_nav: |
  /rl-runs/**
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The command line: cli.md
  - Watching episodes: watching.md
  - Python:
      - The package: python.md
      - API: api.md
  - The paper reproduced: paper.md
  - Benchmark:
      - The benchmark: benchmark.md
      - The randomized world: randomization.md
      - Replaying episodes and Rerun: replay-and-rerun.md
  - RL:
      - Use it from your RL library: rl-libraries.md
      - Training at the env's speed: training.md
      - The pixel agent: pixel-agent.md
      - The race driver: race-driver.md
      - PPO by stable-baselines3, and RLlib: rl.md
      - The shipped models: models.md
  - Results:
      - Overview and published runs: results/index.md
      - PPO by stable-baselines3: results/ppo-sb3.md
      - Training at the env's speed: results/training.md
      - The pixel agent: results/pixel-agent.md
      - The race driver: results/race-driver.md
      - The machines: results/machines.md
  - Performance: performance.md
  - Reliability: reliability.md
  - Architecture: architecture.md
  - Changelog: changelog.md
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    absolute_links: warn
    unrecognized_links: warn
    anchors: warn
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      # the pages include ARCHITECTURE.md, CHANGELOG.md, the README's quick start and the
      # package page from the repository root: one source of truth for each
      base_path: ["."]
      check_paths: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          # static analysis (griffe): the package is read, not imported
          paths: [python-client/python]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            heading_level: 3
