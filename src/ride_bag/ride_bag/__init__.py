"""rosbag2-compatible MCAP bags without rosbag2: writer, reader, recorder and player.

Format code (no node logic, usable from CLIs and tests):

* :class:`ride_bag.writer.BagWriter` - write a bag laid out as ``ros2 bag record -s mcap``;
* :class:`ride_bag.reader.BagReader` - read rosbag2 directories (MCAP or sqlite3, compressed
  per file or per message), bare or unfinished ``.mcap`` and ``.db3`` files and ROS 1 bags,
  the format told by the magic bytes (:mod:`ride_bag.sniff`), each storage behind
  :class:`ride_bag.storage.Storage`; :meth:`~ride_bag.reader.BagReader.read_imu`,
  :meth:`~ride_bag.reader.BagReader.read_joint_state` and
  :meth:`~ride_bag.reader.BagReader.read_odometry` are the vectorised paths;
* :mod:`ride_bag.definitions`, :mod:`ride_bag.qos`, :mod:`ride_bag.metadata` - schema texts
  and type hashes, offered QoS and rosbag2's rules, metadata.yaml;
* :mod:`ride_bag.cdr` - the XCDR1 codecs of the suite's streams (numpy, no rclpy).

No module here but the nodes imports ROS; the rclpy side (message classes, exact serialisation,
QoS profiles) is ``ridecomfort_ros.messages`` and ``ridecomfort_ros.profiles``.

Nodes (thin adapters): :mod:`ride_bag.bag_recorder_node` (``bag_recorder_node``) and
:mod:`ride_bag.bag_player_node` (``bag_player_node``). ``docs/bag_format.md`` explains the format.
"""

from importlib import import_module

#: What the package exports, by the submodule that owns it. Loaded on first use (PEP 562), so
#: that importing a light submodule (``ride_bag.definitions``, ``ride_bag.qos``) does not load
#: the MCAP reader and writer, which every ``ridecomfort`` command would pay for at start.
_EXPORTS = {
    'BagError': 'errors', 'BagExistsError': 'errors', 'CorruptBagError': 'errors',
    'NotABagError': 'errors', 'TopicNotFoundError': 'errors', 'UnsupportedBagError': 'errors',
    'WriteError': 'errors',
    'ImuSeries': 'cdr.imu', 'JointStateSeries': 'cdr.joint_state',
    'OdometrySeries': 'cdr.odometry', 'SpeedSeries': 'cdr.odometry',
    'BagMessage': 'reader', 'BagReader': 'reader', 'RawBatch': 'storage', 'RawMessages': 'reader',
    'TopicInfo': 'reader', 'open_bag': 'reader',
    'BagWriter': 'writer',
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    owner = _EXPORTS.get(name)
    if owner is None:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    value = getattr(import_module(f'.{owner}', __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
