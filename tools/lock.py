"""Print a pinned lock (requirements.txt) of the distributions installed in the running interpreter.

Run by ``make lock`` in a temporary venv where requirements.in was installed. Only distributions with a
RECORD are installable: the ROS wheels also ship egg-info metadata under names such as ``rclpy==7.1.5``
that no index serves, so those must not be in the lock.
"""

import importlib.metadata as md

SKIP = ('pip', 'setuptools', 'wheel', 'mtmb-ros', 'mtmb_ros')


def lock_lines():
    """Return the sorted ``name==version`` lines of the installable distributions."""
    rows = {}
    for dist in md.distributions():
        if dist.files is None or dist.read_text('RECORD') is None:
            continue  # egg-info shipped inside a ROS wheel, not an installable distribution
        name = dist.metadata['Name']
        if name.lower() in SKIP:
            continue
        rows[name.lower()] = f'{name}=={dist.version}'
    rows['ros-jazzy-rclpy'] = rows['ros-jazzy-rclpy'].replace('ros-jazzy-rclpy', 'ros-jazzy-rclpy[fastrtps]')
    return sorted(rows.values(), key=str.lower)


if __name__ == '__main__':
    print('# Pinned lock of requirements.in for Python 3.11 (regenerate with: make lock).')
    print('\n'.join(lock_lines()))
