# Mapping of the cart-pendulum example (examples/cart_pendulum.py) for topic_adapter and
# `ebf_identifier identify`: states from sensor_msgs/JointState, the input from
# std_msgs/Float64MultiArray. Only standard messages; nothing of this project's.
/**:
  ros__parameters:
    mapping:
      name: cart_pendulum
      description: pendulum hanging from a cart on a spring, pushed by a force
      dt: 0.01
      staleness: 0.1
      time: auto          # JointState has a header: its stamp; Float64MultiArray: receive time
      states: [p, theta, v, omega]
      inputs: [F]
      # the vehicle starts at rest, hanging: that equilibrium is the reference
      reference: {mode: given, x_ref: [0.0, 0.0, 0.0, 0.0], u_ref: [0.0]}
      signal:
        p: {topic: /cart/joint_states, type: sensor_msgs/msg/JointState, field: 'position[0]',
            unit: m, rule: linear}
        theta: {topic: /cart/joint_states, type: sensor_msgs/msg/JointState,
                field: 'position[1]', unit: rad, rule: linear}
        v: {topic: /cart/joint_states, type: sensor_msgs/msg/JointState, field: 'velocity[0]',
            unit: m/s, rule: linear}
        omega: {topic: /cart/joint_states, type: sensor_msgs/msg/JointState,
                field: 'velocity[1]', unit: rad/s, rule: linear}
        F: {topic: /cart/force, type: std_msgs/msg/Float64MultiArray, field: 'data[0]',
            unit: 'N', rule: latest}   # quoted: YAML reads a bare N as false
