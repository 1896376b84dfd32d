# The identifier's parameters for the cart-pendulum example (n = 4 states, m = 1 input):
# the identifier.* part of a scenario, no plant or program (the system is the bag's or the
# topics'). G0, H0 empty: start from the linear model fitted on the training window.
/**:
  ros__parameters:
    identifier:
      integrator: rk4
      C: [-5.0, 0.0, 0.0, 0.0,  0.0, -5.0, 0.0, 0.0,  0.0, 0.0, -5.0, 0.0,  0.0, 0.0, 0.0, -5.0]
      P: [1.0, 0.0, 0.0, 0.0,  0.0, 1.0, 0.0, 0.0,  0.0, 0.0, 1.0, 0.0,  0.0, 0.0, 0.0, 1.0]
      Gamma: [0.0, 0.0, 0.0, 0.0,  0.0, 0.0, 0.0, 0.0,  5.0, 5.0, 5.0, 5.0,  5.0, 5.0, 5.0, 5.0]
      Lambda: [0.0, 0.0, 5.0, 5.0]
      vary: [g31, g32, g33, g34, g41, g42, g43, g44, h31, h41]
