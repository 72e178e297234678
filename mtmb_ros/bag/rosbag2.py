"""rosbag2's bag folder: ``NAME/metadata.yaml`` beside ``NAME/NAME_0.mcap``, as ``ros2 bag record -s mcap`` leaves it.

:class:`FolderWriter` writes the MCAP file (:class:`~mtmb_ros.bag.mcap_bag.BagWriter`) and, at :meth:`close`,
the bag's metadata: ``metadata.yaml`` (``rosbag2_bagfile_information``, version 9, ROS 2 Jazzy's: storage
``mcap``, the start and duration, per topic its name, type, ``cdr``, the offered QoS profiles and the type's
RIHS01 hash, with its count, and the one file) and the same text in the MCAP file's ``rosbag2`` metadata record
(``serialized_metadata``, with ``ROS_DISTRO``), which rosbag2 reads when it opens the file alone. rosbag2 and
rosbags open the folder; :func:`bag_files` finds the MCAP files of a folder (or takes a file as it is).
"""

import os
from typing import Any, Dict, List, Mapping, Optional

import yaml

from mtmb_ros.bag.mcap_bag import _INFINITE, BagError, BagWriter, Qos

VERSION = 9
DISTRO = 'jazzy'
METADATA = 'metadata.yaml'


def _qos_rows(profiles: List[Qos]) -> List[Qos]:
    """Return version 9's offered QoS profiles (a list of dicts, policies by name) of :func:`mcap_bag.qos_yaml`'s."""
    return [{'history': p.get('history', 'keep_last'), 'depth': int(p.get('depth', 10)),
             'reliability': p.get('reliability', 'reliable'), 'durability': p.get('durability', 'volatile'),
             'deadline': dict(_INFINITE), 'lifespan': dict(_INFINITE),
             'liveliness': p.get('liveliness', 'automatic'), 'liveliness_lease_duration': dict(_INFINITE),
             'avoid_ros_namespace_conventions': False} for p in profiles]


def bagfile_information(w: BagWriter, file_name: str) -> Dict[str, Any]:
    """Return ``rosbag2_bagfile_information`` of what ``w`` wrote into ``file_name``."""
    count = sum(w.counts.values())
    start = w.start_ns or 0
    duration = (w.end_ns - start) if w.end_ns is not None else 0
    topics = [{'topic_metadata': {'name': topic, 'type': w.types[topic], 'serialization_format': 'cdr',
                                  'offered_qos_profiles': _qos_rows(w.qos[topic]),
                                  'type_description_hash': w.hashes[topic]},
               'message_count': w.counts[topic]} for topic in w.types]
    return {'version': VERSION, 'storage_identifier': 'mcap', 'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start}, 'message_count': count,
            'topics_with_message_count': topics, 'compression_format': '', 'compression_mode': '',
            'relative_file_paths': [file_name],
            'files': [{'path': file_name, 'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration}, 'message_count': count}],
            'custom_data': None, 'ros_distro': DISTRO}


class FolderWriter(BagWriter):
    """A :class:`BagWriter` into a new bag folder ``folder`` (which must not exist), with its metadata."""

    def __init__(self, folder: str) -> None:
        folder = folder.rstrip(os.sep) or folder
        if os.path.exists(folder):
            raise BagError(f'{folder} exists: choose another output')
        os.makedirs(folder)
        self.folder = folder
        self.file_name = f'{os.path.basename(os.path.abspath(folder))}_0.mcap'
        super().__init__(os.path.join(folder, self.file_name))
        self._done = False

    def close(self, metadata: Optional[Mapping[str, str]] = None) -> None:
        """Write the metadata record, close the MCAP file and write ``metadata.yaml`` (idempotent)."""
        if self._done:
            return
        info = bagfile_information(self, self.file_name)
        text = yaml.safe_dump(info, sort_keys=False)
        super().close({'serialized_metadata': text, 'ROS_DISTRO': DISTRO})
        with open(os.path.join(self.folder, METADATA), 'w') as f:
            yaml.safe_dump({'rosbag2_bagfile_information': info}, f, sort_keys=False)
        self._done = True


def bag_files(path: str) -> List[str]:
    """Return the MCAP files of a bag: a folder's (from its ``metadata.yaml``, else its ``*.mcap``), or ``path``."""
    if not os.path.isdir(path):
        if not os.path.exists(path):
            raise BagError(f'{path}: no such file or folder')
        return [path]
    meta = os.path.join(path, METADATA)
    if os.path.exists(meta):
        try:
            with open(meta) as f:
                info = yaml.safe_load(f)['rosbag2_bagfile_information']
            names = [os.path.basename(p) for p in info['relative_file_paths']]
        except (OSError, yaml.YAMLError, KeyError, TypeError) as e:
            raise BagError(f'{meta}: not rosbag2 metadata ({e})') from None
    else:
        names = sorted(n for n in os.listdir(path) if n.endswith('.mcap'))
    files = [os.path.join(path, n) for n in names]
    if not files or not all(os.path.exists(p) for p in files):
        raise BagError(f'{path}: no MCAP file of the bag found ({", ".join(names) or "none listed"})')
    if any(not p.endswith('.mcap') for p in files):
        raise BagError(f'{path}: only MCAP storage is read here ({", ".join(names)})')
    return files
