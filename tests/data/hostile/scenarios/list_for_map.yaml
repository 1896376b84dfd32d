/**:
  ros__parameters:
    - scenario
    - plant
