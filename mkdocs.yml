site_name: perceptlab
site_description: Perceptual rating experiments over pre-rendered clips
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  _gen/

theme:
  name: material
  font: false          # the system's fonts: the site needs no network
  features:
    - navigation.sections
    - navigation.indexes
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      toggle: {icon: material/brightness-7, name: Dark}
    - scheme: slate
      toggle: {icon: material/brightness-4, name: Light}

markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - footnotes
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite

hooks:
  - docs/_gen/hooks.py

plugins:
  - search
  - gen-files:
      scripts:
        - docs/_gen/reference.py
  - mkdocstrings:
      handlers:
        python:
          paths: [build/docs-api]
          options:
            docstring_style: numpy
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            members_order: source
            filters: ["!^_"]

validation:
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
  omitted_files: warn

nav:
  - Home: index.md
  - Tutorial:
      - tutorial/index.md
      - 1. Run the demo: tutorial/demo.md
      - 2. Write a first design: tutorial/first-design.md
      - 3. Run it on Prolific: tutorial/prolific.md
      - 4. Analyse it: tutorial/analyse.md
  - How-to guides:
      - how-to/index.md
      - Deploy behind nginx: how-to/deploy-nginx.md
      - Run with Docker: how-to/docker.md
      - Serve clips from a CDN: how-to/cdn.md
      - An adaptive 2AFC study: how-to/adaptive-2afc.md
      - Choice trials with fixed pairs: how-to/choice-pairs.md
      - Rate on several scales: how-to/several-scales.md
      - Add a questionnaire: how-to/questionnaires.md
      - Another language: how-to/languages.md
      - Devices and accessibility: how-to/devices.md
      - Check designs in your editor: how-to/editor-schema.md
      - The thesis's experiments: how-to/thesis.md
      - Look at the faces: how-to/contact-sheet.md
      - MTurk and other panels: how-to/panels.md
      - The dashboard: how-to/dashboard.md
      - Screen data quality: how-to/data-quality.md
      - Consent, withdrawal, erasure: how-to/withdrawal.md
      - Simulate and plan N: how-to/power.md
      - Preregister: how-to/preregister.md
      - Method and Results sections: how-to/methods-section.md
      - Export (tidy, Psych-DS): how-to/psych-ds.md
      - A replication bundle with R: how-to/replication-bundle.md
      - The analysis as a library: how-to/analysis-library.md
      - Tests and benchmarks: how-to/tests.md
  - Reference:
      - reference/index.md
      - The perceptlab command: reference/cli.md
      - The design file: reference/design-schema.md
      - Export columns: reference/export-columns.md
      - Settings: reference/settings.md
      - The participant API: reference/participant-api.md
      - perceptlab.analysis: reference/analysis.md
      - Stimuli: reference/stimuli.md
  - Explanation:
      - explanation/index.md
      - Architecture: explanation/architecture.md
      - Guarantees: explanation/guarantees.md
      - Threat model: explanation/threat-model.md
      - What is stored: explanation/privacy.md
      - Panels, identity, quotas: explanation/panels.md
      - Adaptive procedures: explanation/adaptive.md
      - Scaling: explanation/scaling.md
      - Benchmarks: explanation/benchmarks.md
      - Statistics: explanation/statistics.md
      - Faces: explanation/faces.md
