"""``mtmb interface list|package|show``: the installed types, read from the ament index."""

import glob
import os

from ros_session import HERE, mtmb_inproc, run_mtmb, test_env as ros_test_env

#: The package's interfaces as msg_defs/ defines them (msg/*.msg, srv/*.srv).
DEFINED = sorted(f'mtmb_interfaces/{os.path.basename(os.path.dirname(p))}/{os.path.splitext(os.path.basename(p))[0]}'
                 for kind in ('msg', 'srv')
                 for p in glob.glob(os.path.join(os.path.dirname(HERE), 'msg_defs', kind, f'*.{kind}')))


def test_interface_list_show_package(capsys):
    code, out = mtmb_inproc('interface', 'list')
    lines = out.splitlines()
    assert code == 0 and lines[0] == 'Messages:' and 'Services:' in lines and 'Actions:' in lines
    assert '    mtmb_interfaces/msg/Situation' in lines and '    mtmb_interfaces/srv/RunEpisode' in lines
    assert '    std_srvs/srv/SetBool' in lines
    code, out = mtmb_inproc('interface', 'package', 'mtmb_interfaces')
    assert code == 0 and sorted(out.split()) == DEFINED and len(DEFINED) == 16
    code, out = mtmb_inproc('interface', 'show', 'mtmb_interfaces/msg/Fault')
    assert code == 0 and 'uint8 AMPUTATED=3' in out and 'string joint' in out
    code, _ = mtmb_inproc('interface', 'show', 'mtmb_interfaces/msg/Nope')
    assert code == 1 and 'unknown interface' in capsys.readouterr().err
    code, _ = mtmb_inproc('interface', 'package', 'no_such_package')
    assert code == 1 and "unknown interface package 'no_such_package'" in capsys.readouterr().err


def test_interface_commands_never_join_the_ros_graph():
    # Domain 250 is above DDS's highest (232): no participant can be created on it, so a command that joined
    # the graph would fail there (node list does, as a check of the premise). The interface commands read the
    # ament index only: they answer at once, with no discovery to wait for.
    env = ros_test_env(ROS_DOMAIN_ID='250')
    r = run_mtmb('interface', 'list', '-m', env=env, check=0)
    assert '    mtmb_interfaces/msg/EpisodeResult' in r.stdout.splitlines() and 'Services:' not in r.stdout
    r = run_mtmb('interface', 'show', 'mtmb_interfaces/srv/RunEpisode', env=env, check=0)
    assert '---' in r.stdout.splitlines()
    r = run_mtmb('node', 'list', '--spin-time', '0.5', env=env)
    assert r.returncode != 0 and 'domainId is over 232' in r.stdout + r.stderr
