"""ROS 1 message types of a bag as ROS 2 types: names, CDR conversion, definitions.

A ROS 1 bag carries each connection's full ``.msg`` definition. ``rosbags`` (Ternaris,
Apache-2.0) parses those into a typestore and converts ROS 1 serialisation to CDR byte by byte
(``Typestore.ros1_to_cdr``); with the ROS 2 ``std_msgs/msg/Header`` registered in place of
ROS 1's, the conversion drops ``Header.seq`` (what ``rosbags-convert`` does). The converted
bytes are then what a ROS 2 publisher of the type would send, provided the bag's definition
has the wire format of the ROS 2 type (checked field by field against rosbags' Jazzy
typestore): ``sensor_msgs/Imu``, ``nav_msgs/Odometry``, ``sensor_msgs/JointState`` and most of
common_interfaces do. A type that differs is left as ROS 1 bytes (serialization format
``ros1``); a type ROS 2 does not have is converted with its own definition, and its ROS 2
``.msg`` text is generated for viewers.
"""

from __future__ import annotations

from .storage import first_line

#: ROS 1 types renamed in ROS 2 with the same wire format (as rosbags-convert renames them).
RENAMES = {'tf/msg/tfMessage': 'tf2_msgs/msg/TFMessage'}
HEADER = 'std_msgs/msg/Header'
# primitives of one size share a wire format (ROS 1 ``char`` is uint8, ``byte`` int8)
_SIZES = {'bool': 1, 'byte': 1, 'char': 1, 'int8': 1, 'uint8': 1, 'octet': 1, 'int16': 2,
          'uint16': 2, 'int32': 4, 'uint32': 4, 'float32': 4, 'int64': 8, 'uint64': 8,
          'float64': 8}


def ros2_name(ros1_type: str) -> str:
    """``sensor_msgs/Imu`` -> ``sensor_msgs/msg/Imu`` (and the renames of :data:`RENAMES`)."""
    parts = ros1_type.strip().split('/')
    name = f'{parts[0]}/msg/{parts[-1]}' if len(parts) == 2 else ros1_type.strip()
    return RENAMES.get(name, name)


class Ros1Types:
    """The types of a bag's connections: ``definitions`` is ROS 2 type name -> ROS 1 text."""

    def __init__(self, definitions: dict[str, str]):
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore
        self.ros2 = get_typestore(Stores.ROS2_JAZZY)
        self.store = get_typestore(Stores.EMPTY)
        self.problems: list[str] = []
        types: dict = {}
        for name, text in definitions.items():
            try:
                parsed = get_types_from_msg(text, name)
            except Exception as e:        # rosbags raises its own parse errors
                self.problems.append(f'the ROS 1 definition of {name} does not parse ({first_line(e)})')
                continue
            for k, v in parsed.items():
                types.setdefault(k, v)
        if HEADER in self.ros2.fielddefs:
            types[HEADER] = self.ros2.fielddefs[HEADER]
        try:
            self.store.register(types)
        except Exception as e:            # conflicting definitions of one type
            self.problems.append(f'the bag\'s ROS 1 definitions conflict ({first_line(e)})')
        self._status: dict[str, str] = {}

    def status(self, name: str) -> str:
        """Return how the ROS 1 type ``name`` is converted.

        ``ros2`` (same wire format as the ROS 2 type), ``custom`` (no such ROS 2 type: converted with
        the bag's definition), ``differs`` (left as ROS 1) or ``unknown`` (no definition in the bag).
        """
        if name not in self._status:
            try:
                if name not in self.store.fielddefs:
                    s = 'unknown'
                elif name not in self.ros2.fielddefs:
                    s = 'custom' if self._complete(name, set()) else 'unknown'
                else:
                    s = 'ros2' if self._same_wire(name, name, set()) else 'differs'
            except (KeyError, IndexError, TypeError, ValueError):   # a definition cut short
                s = 'unknown'
            self._status[name] = s
        return self._status[name]

    def _complete(self, name: str, seen: set) -> bool:
        """Return True if every type ``name`` refers to has a definition in the bag."""
        from rosbags.interfaces import Nodetype
        if name in seen:
            return True
        seen.add(name)
        if name not in self.store.fielddefs:
            return False
        for _, desc in self.store.fielddefs[name][1]:
            sub = desc[1][0] if desc[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE) else desc
            if sub[0] == Nodetype.NAME and not self._complete(sub[1], seen):
                return False
        return True

    def _same_wire(self, a: str, b: str, seen: set) -> bool:
        from rosbags.interfaces import Nodetype
        if (a, b) in seen or a == HEADER:
            return True
        seen.add((a, b))
        fa, fb = self.store.fielddefs[a][1], self.ros2.fielddefs[b][1]
        if len(fa) != len(fb):
            return False
        for (_, da), (_, db) in zip(fa, fb):
            if da[0] != db[0]:
                return False
            sa = da[1][0] if da[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE) else da
            sb = db[1][0] if db[0] in (Nodetype.ARRAY, Nodetype.SEQUENCE) else db
            if da[0] == Nodetype.ARRAY and da[1][1] != db[1][1]:
                return False
            if sa[0] != sb[0]:
                return False
            if sa[0] == Nodetype.BASE:
                if _SIZES.get(sa[1][0], sa[1][0]) != _SIZES.get(sb[1][0], sb[1][0]):
                    return False
            elif sa[0] == Nodetype.NAME:
                if sb[1] not in self.ros2.fielddefs or sa[1] not in self.store.fielddefs or \
                        not self._same_wire(sa[1], sb[1], seen):
                    return False
        return True

    def to_cdr(self, raw, name: str) -> bytes:
        """ROS 1 bytes of type ``name`` as little-endian CDR (ValueError if they do not fit)."""
        try:
            return bytes(self.store.ros1_to_cdr(raw, name))
        except Exception as e:            # rosbags' SerdeError, struct and index errors
            raise ValueError(f'not a valid ROS 1 {name} ({first_line(e)})') from None

    def ros2_definition(self, name: str) -> str:
        """Return the ROS 2 ``.msg`` text of ``name`` (with its dependencies), for a viewer."""
        try:
            return self.store.generate_msgdef(name, ros_version=2)[0]
        except Exception:                 # a type rosbags cannot render
            return ''
