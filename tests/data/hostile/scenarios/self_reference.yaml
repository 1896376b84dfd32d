# A map that contains itself.
/**: &loop
  ros__parameters:
    scenario:
      name: loop
    me: *loop
