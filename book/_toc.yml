format: jb-book
root: intro
parts:
  - caption: The method
    chapters:
      - file: theory
      - file: detection
      - file: results/experiments
  - caption: The models
    chapters:
      - file: validation
        sections:
          - file: results/validation
      - file: results/accuracy
  - caption: Results
    chapters:
      - file: results/epochs
      - file: results/fitness
      - file: results/snapshots
      - file: results/efficiency
      - file: results/noise
      - file: conclusions
  - caption: Beyond the paper
    chapters:
      - file: results/accuracy_cost
      - file: results/beyond
      - file: results/uncertainty
      - file: trust
      - file: results/calibration
      - file: results/outlook
      - file: results/count
      - file: results/specimen
  - caption: The companion
    chapters:
      - file: results/differences
      - file: reproduce
      - file: api
