"""A small "vehicle" that knows nothing of this project: a pendulum hanging from a cart.

It publishes only standard messages: ``sensor_msgs/JointState`` on ``/cart/joint_states``
(position [p m, theta rad], velocity [v m/s, omega rad/s], header stamped with the ROS clock)
and the force it is pushed with as ``std_msgs/Float64MultiArray`` on ``/cart/force``
(``data[0]``, N), every ``DT`` (a timer). Between two publications the motion is integrated
over the time that really passed on the ROS clock (:func:`advance`), so the states agree with
their stamps even when a tick is late. ``examples/cart_pendulum_mapping.yaml``
maps them to x and u.

Run it beside ``topic_adapter`` (see the README)::

    python examples/cart_pendulum.py --ros-args -p duration:=60.0 -p wait_for_subscribers:=1

The model (cart of mass M on a spring k with damping c, a point mass m on a rod l with pivot
damping b; theta = 0 hanging down):

    (M + m) pdd + m l (thdd cos th - thd^2 sin th) = F - k p - c v
    m l^2 thdd + m l pdd cos th = -m g l sin th - b thd

The force is a sum of sines (rich enough to identify from). :func:`simulate` gives the same
trajectory without ROS (for a bag written by an independent writer).
"""

import math
import sys

import numpy as np

#: the cart-pendulum's constants: M kg, m kg, l m, g m/s^2, k N/m, c N s/m, b N m s
M, MASS, L, G, K, C, B = 1.0, 0.3, 0.5, 9.81, 4.0, 0.8, 0.02
#: sample step of the vehicle's publications, s
DT = 0.01


def force(t: float) -> float:
    """The input, N: a sum of three sines."""
    return 2.0 * math.sin(1.3 * t) + 1.0 * math.sin(3.7 * t + 0.4) + 0.5 * math.sin(7.1 * t)


def f(x: np.ndarray, u: float) -> np.ndarray:
    """xdot of x = [p, theta, v, omega] under force u (the equations of the module)."""
    p, th, v, w = x
    s, c = math.sin(th), math.cos(th)
    # mass matrix [[M + m, m l c], [m l c, m l^2]] [pdd, thdd] = rhs
    a11, a12, a22 = M + MASS, MASS * L * c, MASS * L * L
    r1 = u - K * p - C * v + MASS * L * w * w * s
    r2 = -MASS * G * L * s - B * w
    det = a11 * a22 - a12 * a12
    return np.array([v, w, (a22 * r1 - a12 * r2) / det, (a11 * r2 - a12 * r1) / det])


def step(x: np.ndarray, t: float, dt: float, substeps: int = 10) -> np.ndarray:
    """x after dt (RK4 in ``substeps``, the force held at its value at t)."""
    u = force(t)
    h = dt / substeps
    for _ in range(substeps):
        k1 = f(x, u)
        k2 = f(x + 0.5 * h * k1, u)
        k3 = f(x + 0.5 * h * k2, u)
        k4 = f(x + h * k3, u)
        x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def advance(x: np.ndarray, t0: float, t1: float) -> np.ndarray:
    """x at t1 s from x at t0 s, the force of each DT interval held over it (as :func:`simulate`),
    whatever t0 and t1 are: the vehicle's motion does not depend on when its timer runs."""
    while t1 - t0 > 1e-12:
        k = math.floor(t0 / DT + 1e-9)
        end = min((k + 1) * DT, t1)
        x = step(x, k * DT, end - t0)
        t0 = end
    return x


def simulate(duration: float, dt: float = DT):
    """``t`` (N,), ``X`` (N, 4), ``U`` (N,) of the vehicle from rest, without ROS."""
    N = int(round(duration / dt)) + 1
    X = np.zeros((N, 4))
    t = np.arange(N) * dt
    for k in range(1, N):
        X[k] = step(X[k - 1], t[k - 1], dt)
    return t, X, np.array([force(tk) for tk in t])


def main(args=None) -> int:
    """The vehicle node: publish JointState and the force every DT until ``duration`` s.

    Parameters: ``duration`` (s, 30.0); ``wait_for_subscribers`` (0): start once that many
    subscriptions have matched each of its two topics.
    """
    import rclpy
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    rclpy.init(args=args)
    node = Node('cart_pendulum')
    duration = node.declare_parameter('duration', 30.0).value
    # start once this many subscriptions (the topic_adapter's) have matched each topic, so
    # that the first messages are not lost to discovery
    wait = node.declare_parameter('wait_for_subscribers', 0).value
    joints = node.create_publisher(JointState, '/cart/joint_states', 100)
    push = node.create_publisher(Float64MultiArray, '/cart/force', 100)
    # t: the vehicle's time, s, on the ROS clock from its first tick; the motion follows it
    # (a late tick integrates longer), so the stamps and the states agree on a busy machine
    state = {'t0': None, 't': 0.0, 'x': np.zeros(4)}

    def tick():
        now = node.get_clock().now()
        if state['t0'] is None:
            state['t0'] = now.nanoseconds
        t = (now.nanoseconds - state['t0']) * 1e-9
        if t > state['t']:
            state['x'] = advance(state['x'], state['t'], t)
        state['t'] = t
        msg = JointState(name=['cart', 'pendulum'])
        msg.header.stamp = now.to_msg()
        msg.position = [float(state['x'][0]), float(state['x'][1])]
        msg.velocity = [float(state['x'][2]), float(state['x'][3])]
        joints.publish(msg)
        # the force acting now: that of the DT interval t is in
        push.publish(Float64MultiArray(data=[force(math.floor(t / DT + 1e-9) * DT)]))

    try:
        while rclpy.ok() and min(joints.get_subscription_count(),
                                 push.get_subscription_count()) < wait:
            rclpy.spin_once(node, timeout_sec=0.05)
        node.create_timer(DT, tick)
        while rclpy.ok() and state['t'] <= duration:
            rclpy.spin_once(node, timeout_sec=0.1)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
