/**:
  ros__parameters:
    scenario:
      name: unknown_model
    plant:
      model: warp_drive
