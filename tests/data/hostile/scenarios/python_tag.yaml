/**:
  ros__parameters: !!python/object/apply:os.system ["echo pwned"]
