# The worked example: the phyphox drives in tests/data as a survey (docs/survey.md).
# Paths are relative to this file's folder.
drives:
  - path: ../tests/data/phyphox-gyor/*.zip
    car: phone-car
cars:
  phone-car:
    calibration: null # no calibration file: the nominal car, flagged uncalibrated
network: null # none: 100 m sections built from the drives' own tracks
output: ../results/survey
section_m: 100
tolerance_m: 15
