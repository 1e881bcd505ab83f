"""A tiny node run by :func:`ridecomfort_ros.runtime.run` for ``test_runtime.py``.

``runtime_child.py CASE [--ros-args ...]``: ``spin`` spins until a signal; ``done`` ends itself
after three timer ticks; ``raise`` fails in a callback; ``refuse`` is refused while being built;
``hang`` never returns from ``destroy_node`` (the watchdog's case). It prints ``spinning <fully
qualified name> gain=<gain>`` from its first timer tick, and ``destroying``/``destroyed`` around
its teardown, so the test can tell where the process is.
"""

from __future__ import annotations

import sys
import threading

from rclpy.node import Node

from ride_common.parameter_spec import ParameterSpec
from ridecomfort_ros.parameters import check_startup, declare_parameters
from ridecomfort_ros.runtime import run

PARAMETERS = (ParameterSpec('gain', 1.0, 'a gain', minimum=0.0),)


class RuntimeChild(Node):

    def __init__(self, case: str):
        super().__init__('runtime_child')
        declare_parameters(self, PARAMETERS)
        check_startup(self, PARAMETERS)
        self.case, self.ticks = case, 0
        self.create_timer(0.05, self.tick)

    def tick(self):
        self.ticks += 1
        if self.ticks == 1:
            print(f'spinning {self.get_fully_qualified_name()} gain={self.get_parameter("gain").value}',
                  flush=True)
        if self.case == 'raise':
            raise RuntimeError('the callback failed')

    def destroy_node(self):
        print('destroying', flush=True)
        if self.case == 'hang':
            threading.Event().wait()
        super().destroy_node()
        print('destroyed', flush=True)


def main(args=None):
    case = sys.argv[1]

    def make_node():
        if case == 'refuse':
            raise ValueError('the road file is empty\n(a second line the user need not see)')
        return RuntimeChild(case)
    run(make_node, 'runtime_child', args, done=(lambda node: node.ticks >= 3) if case == 'done' else None,
        teardown_timeout_s=1.0 if case == 'hang' else 30.0)


if __name__ == '__main__':
    main()
