/**:
  ros__parameters:
    scenario:
      name: café
