/**:
  ros__parameters:
    scenario:
      name: x
other_node:
  ros__parameters: {}
