/**:
  ros__parameters:
    scenario:
      name: one
      name: two
