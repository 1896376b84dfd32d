# A merge key (<<) with an anchor: anchors are refused wherever they are.
base: &base {dt: 0.02}
/**:
  ros__parameters:
    simulation:
      <<: *base
