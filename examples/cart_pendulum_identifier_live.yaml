# The live identifier of the cart-pendulum example (n = 4 states, m = 1 input): the
# identifier.* part of a scenario, as examples/cart_pendulum_identifier.yaml, with the initial
# G0, H0 given, because a live identifier has no fitted model to start from. Here they say
# only what anyone knows of a cart: pdot = v, thetadot = omega (g13 = g24 = 1); the
# dynamics rows 3 and 4 start at 0 and are identified. (Or paste the A, B that
# `ebf_identifier identify` fitted on an earlier bag: its report prints them as G0, H0.)
#   identifier --ros-args --params-file examples/cart_pendulum_identifier_live.yaml
/**:
  ros__parameters:
    identifier:
      integrator: rk4
      C: [-5.0, 0.0, 0.0, 0.0,  0.0, -5.0, 0.0, 0.0,  0.0, 0.0, -5.0, 0.0,  0.0, 0.0, 0.0, -5.0]
      P: [1.0, 0.0, 0.0, 0.0,  0.0, 1.0, 0.0, 0.0,  0.0, 0.0, 1.0, 0.0,  0.0, 0.0, 0.0, 1.0]
      Gamma: [0.0, 0.0, 0.0, 0.0,  0.0, 0.0, 0.0, 0.0,  5.0, 5.0, 5.0, 5.0,  5.0, 5.0, 5.0, 5.0]
      Lambda: [0.0, 0.0, 5.0, 5.0]
      G0: [0.0, 0.0, 1.0, 0.0,  0.0, 0.0, 0.0, 1.0,  0.0, 0.0, 0.0, 0.0,  0.0, 0.0, 0.0, 0.0]
      H0: [0.0, 0.0, 0.0, 0.0]
      vary: [g31, g32, g33, g34, g41, g42, g43, g44, h31, h41]
