"""The graph discovery the recorder and the live view share, over real DDS.

One graph (a publisher node, a node that only subscribes and the probe that discovers, and in
a participant of its own a node publishing another type on one topic) holds the topics each rule must take or leave:
the returned topics are counted against the ones created.
"""

from __future__ import annotations

import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Int32, String

from ridecomfort_ros.discovery import discover_topics
from ridecomfort_ros.testing import ros_graph

RELIABLE = QoSProfile(depth=5)
BEST_EFFORT = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def test_discovery_takes_the_topics_each_rule_names():
    second = Context()          # one participant takes one type per topic: another type needs its own
    rclpy.init(context=second)
    try:
        other = Node('discovery_other_type', context=second)
        other.create_publisher(Int32, '/disc/two', RELIABLE)
        _check_rules()
        other.destroy_node()
    finally:
        second.try_shutdown()


def _check_rules():
    with ros_graph() as graph:
        pub = graph.add(Node('discovery_pub', context=graph.context))
        listener = graph.add(Node('discovery_listener', context=graph.context))
        created = {'/disc/a': RELIABLE, '/disc/b': BEST_EFFORT, '/disc/latched': LATCHED,
                   '/disc/_hidden': RELIABLE, '/disc/sub/own': RELIABLE, '/elsewhere/x': RELIABLE,
                   '/disc/two': RELIABLE}
        keep = [pub.create_publisher(String, name, qos) for name, qos in created.items()]
        keep += [pub.create_publisher(String, '/disc/a', BEST_EFFORT),     # a second publisher of a
                 listener.create_subscription(String, '/disc/only_subscribed', lambda m: None, RELIABLE)]
        node = graph.probe

        def discovered(**rule):
            return {t.name: t for t in discover_topics(node, prefixes=['/disc/'], **rule)}

        def complete():
            seen = discovered()
            types = dict(node.get_topic_names_and_types())
            return len(seen) == 6 and len(seen['/disc/a'].publishers) == 2 and \
                len(types.get('/disc/two', ())) == 2 and '/disc/only_subscribed' in types
        assert graph.spin_until(complete, timeout=60.0), sorted(discovered())

        # the view's rule: every published topic below the prefixes, hidden ones too
        view = discovered()
        assert sorted(view) == ['/disc/_hidden', '/disc/a', '/disc/b', '/disc/latched', '/disc/sub/own',
                                '/disc/two']
        # the recorder's: no hidden topics, not its own, not those it records already
        recorder = discovered(known={'/disc/latched'}, hidden=False, exclude={'/disc/sub/own'})
        assert sorted(recorder) == ['/disc/a', '/disc/b', '/disc/two']
        # exact names instead of the prefixes (hidden or not, any prefix)
        named = {t.name for t in discover_topics(node, topics=['/disc/_hidden', '/elsewhere/x', '/nope'],
                                                 prefixes=['/disc/'], hidden=False)}
        assert named == {'/disc/_hidden', '/elsewhere/x'}

        a, two = view['/disc/a'], view['/disc/two']
        assert a.type_name == 'std_msgs/msg/String' and a.message_class is String
        assert sorted(o['reliability'] for o in a.offers) == ['best_effort', 'reliable']
        assert [o['reliability'] for o in view['/disc/b'].offers] == ['best_effort']
        assert [o['durability'] for o in view['/disc/latched'].offers] == ['transient_local']
        # a topic with two types: the first one listed is taken, with its publishers only
        assert set(two.types) == {'std_msgs/msg/String', 'std_msgs/msg/Int32'}
        assert len(two.publishers) == len(two.offers) == 1
        assert all(p.topic_type == two.type_name for p in two.publishers)
        del keep
