"""Rendering episodes (mtmb_ros.viz): the recorder, stop highlights, snapshots, the video, the CLI, the figure.

Images are tiny (64x48) and videos short, so that the whole module runs in seconds of rendering. It needs a
headless OpenGL backend (EGL or OSMesa); without one the rendering tests are skipped with the reason. The
session's conftest (run first) has set this process's ROS domain and test mark, which children inherit.
"""

import json
import os
import subprocess
import sys
import time
import types

import numpy as np
import pytest

from mtmb_ros.config import load_config
from mtmb_ros.experiment.situations import sample_situation
from mtmb_ros.scenario.episode import Evaluator
from mtmb_ros.scenario.result import EpisodeResult
from mtmb_ros.viz import gl
from mtmb_ros.viz.record import expected_frames, record_episode, stop_event, stop_names


def run_mtmb(*args, timeout=60.0, check=None):
    """Run ``mtmb`` in a child process with this test session's environment (its ROS domain, its mark).

    Not conftest's helper: test/scenario/conftest.py takes the module name ``conftest`` before this directory.
    """
    r = subprocess.run([sys.executable, '-m', 'mtmb_ros.cli.main'] + [str(a) for a in args], env=dict(os.environ),
                       capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)
    if check is not None:
        assert r.returncode == check, (r.returncode, r.stdout, r.stderr)
    return r


SAVED = ('right', (0.0, 1.0))            # situation 3 of seed 0: the right hand touches at 4.484 s, 10 s (timeout)
STOP = ('right', (0.75, 1.75))            # situation 3 of seed 0: touches at 4.446 s, torso on the wall at 5.510 s
SIZE = (64, 48)


@pytest.fixture(scope='module')
def local():
    ev = Evaluator(load_config())
    return ev, sample_situation(3, 0, ev)


@pytest.fixture(scope='module')
def backend():
    try:
        return gl.select_backend()
    except gl.RenderUnavailable as e:
        pytest.skip(f'no headless OpenGL here: {e}')


def _plain(r):
    d = r.to_dict()
    d.pop('wall_time')
    return d


def test_recording_gives_the_evaluators_result_and_frames_at_the_fps(local):
    ev, s = local
    rec = record_episode(ev, s, *SAVED, fps=5)
    assert _plain(rec.result) == _plain(ev.evaluate(s, *SAVED))
    assert rec.result.status == 'timeout' and rec.result.fitness == 10.0
    assert len(rec.frames) == expected_frames(6.0, 5) == 31
    times = [f.time for f in rec.frames]
    assert np.allclose(np.diff(times), 0.2) and abs(times[0] - 4.0) < 1e-6 and abs(times[-1] - 10.0) < 1e-6
    labels = [i.label for i in rec.snapshots]
    assert labels == ['fault', 'first wall contact', 'end']
    assert abs(rec.snapshots[1].time - rec.touch_times['right']) < 1e-9
    # The reached point is drawn on the wall face where the evaluator says the hand touched.
    x, z = s.wall.to_wall(rec.reached['right'])
    assert np.allclose((x, z), rec.result.reached['right'])
    assert not np.array_equal(rec.snapshots[0].qpos, rec.snapshots[-1].qpos)


def test_an_unwatched_episode_is_unchanged_by_the_observer_argument(local):
    ev, s = local
    calls = []
    watched = ev.evaluate(s, *STOP, on_step=lambda side: calls.append(side.k))
    assert _plain(watched) == _plain(ev.evaluate(s, *STOP))
    assert calls[0] == 0 and calls == list(range(len(calls)))
    assert calls[-1] == round((watched.fitness - s.fault_time) / ev.cfg.sim.control_dt)


def test_stop_names_takes_the_model_names_of_the_stop_event(local):
    ev, s = local
    model = ev.simulator(None).model      # the undamaged robot: every link is there
    r = EpisodeResult(2, 'right', (0.3, 1.0), 4.348, 'self_collision',
                      events=['right hand on the wall at 4.2 s, X=0.1 Z=0.9',
                              'self_collision at 4.348 s: leg_left_3_link-leg_right_3_link'])
    bodies, geoms = stop_names(r, model)
    assert [model.body(b).name for b in bodies] == ['leg_left_3_link', 'leg_right_3_link']
    assert geoms == []
    # Another wording and unknown names: only the model's names count; the wall and floor are not highlighted.
    r.events = ['self_collision (sphere 7 of leg_left_4_link near the wall) at 4.3 s: knee_sphere_2, leg_right_4_link']
    bodies, geoms = stop_names(r, model)
    assert sorted(model.body(b).name for b in bodies) == ['leg_left_4_link', 'leg_right_4_link']
    assert geoms == []
    # A geom name (e.g. a model sphere) is highlighted as a geom.
    r.events = ['forbidden_wall_contact at 5.15 s: wall_body-torso_2_link']
    assert [model.body(b).name for b in stop_names(r, model)[0]] == ['torso_2_link']
    r.events = ['self_collision at 4.3 s: knee_sphere_2']
    fake = types.SimpleNamespace(body=_lookup({}), geom=_lookup({'knee_sphere_2': 7}), geom_bodyid=[])
    assert stop_names(r, fake) == ([], [7])
    # No names, or a timeout: nothing to highlight, and no stop event for a timeout.
    r.events = ['self_collision at 4.3 s']
    assert stop_names(r, model) == ([], [])
    r.status, r.events = 'timeout', ['right hand on the wall at 4.2 s']
    assert stop_event(r) is None and stop_names(r, model) == ([], [])


def _lookup(names):
    def find(name):
        if name not in names:
            raise KeyError(name)
        return types.SimpleNamespace(id=names[name])
    return find


def _red(img):
    img = img.astype(int)
    return int(((img[..., 0] > 150) & (img[..., 1] < 80) & (img[..., 2] < 80)).sum())


def test_render_writes_the_snapshots_and_a_video_with_one_frame_per_period(local, backend, tmp_path):
    import imageio.v2 as imageio
    from mtmb_ros.viz.render import render_recording
    ev, s = local
    rec = record_episode(ev, s, *SAVED, fps=5)
    out = tmp_path / 'saved'
    summary = render_recording(rec, str(out), size=SIZE, backend=backend)
    files = sorted(p.name for p in out.iterdir())
    snaps = [f for f in files if f.startswith('snapshot_')]
    assert len(snaps) == 3 and 'episode.mp4' in files and 'render.json' in files
    assert [x['what'] for x in summary['snapshots']] == ['fault', 'first wall contact', 'end']
    for name in snaps:
        img = imageio.imread(out / name)
        assert img.shape[:2] == (SIZE[1], SIZE[0]) and img.std() > 5      # an image, not a blank
    reader = imageio.get_reader(out / 'episode.mp4')
    try:
        assert reader.count_frames() == summary['frames'] == expected_frames(6.0, 5) == 31
        assert reader.get_meta_data()['fps'] == 5
    finally:
        reader.close()
    assert json.loads((out / 'render.json').read_text())['status'] == 'timeout'


def test_the_bodies_of_a_stop_are_highlighted_at_the_end(backend, tmp_path):
    from mtmb_ros.viz.render import EpisodeScene
    # The robot-mesh rule (with robot-robot contacts): situation 2 of seed 0 stops on the knees at 4.464 s.
    ev = Evaluator(load_config(overrides={'simulation': {'self_contacts': True},
                                          'scenario': {'stop_rules': 'robot_meshes'}}))
    s = sample_situation(2, 0, ev)
    rec = record_episode(ev, s, 'right', (0.3, 1.0), fps=25)
    assert rec.result.status == 'self_collision' and rec.result.fitness == 4.464
    scene = EpisodeScene(rec, 320, 240, backend=backend)
    try:
        assert sorted(rec.model.body(b).name for b in scene.stop_bodies) == ['leg_left_4_link', 'leg_right_4_link']
        start, end = scene.image(rec.snapshots[0]), scene.image(rec.snapshots[-1])
    finally:
        scene.close()
    assert _red(end) > 50 and _red(start) < _red(end) / 10


def _results_folder(path, s):
    """Write a results folder with the layout of mtmb_ros.experiment.results: one situation, two logged episodes."""
    os.makedirs(path)
    (path / 'config.yaml').write_text('{}\n')
    (path / 'situations.json').write_text(json.dumps([s.describe()]))
    rows = [{'n': 1, 'situation': s.id, 'hands': 'right', 'command': list(STOP[1]), 'fitness': 5.510,
             'status': 'forbidden_wall_contact'},
            {'n': 2, 'situation': s.id, 'hands': 'right', 'command': list(SAVED[1]), 'fitness': 10.0,
             'status': 'timeout'}]
    (path / 'evaluations.jsonl').write_text(''.join(json.dumps(r) + '\n' for r in rows))
    archives = [{'task': 2 * s.id, 'situation': s.id, 'hands': 'right', 'elites': [
        {'command': list(SAVED[1]), 'fitness': 10.0, 'cell': [0, 4], 'evaluation': 2},
        {'command': [0.1, 1.2], 'fitness': 5.0, 'cell': [0, 5], 'evaluation': 3}]},
        {'task': 2 * s.id + 1, 'situation': s.id, 'hands': 'both', 'elites': []}]
    (path / 'archives.json').write_text(json.dumps(archives))
    return path


def test_cli_render_and_render_from_a_results_folder(local, backend, tmp_path):
    _, s = local
    out = tmp_path / 'cli'
    r = run_mtmb('render', '--situation-seed', 0, '--situation', 3, '--hands', 'right', '--command', *STOP[1],
                 '--out', out, '--size', '64x48', timeout=240, check=0)
    assert 'forbidden_wall_contact at 5.510 s' in r.stdout
    assert sorted(p.name for p in out.iterdir()) == ['episode.mp4', 'render.json', 'snapshot_4.000.png',
                                                     'snapshot_4.446.png', 'snapshot_5.510.png']
    summary = json.loads((out / 'render.json').read_text())
    assert summary['frames'] == expected_frames(1.510, 25) == 38
    folder = _results_folder(tmp_path / 'results', s)
    r = run_mtmb('render', '--from', folder, '--evaluation', 1, '--size', '64x48', '--no-video', timeout=240,
                 check=0)
    assert 'logged: forbidden_wall_contact at 5.510 s' in r.stdout and 'differs' not in r.stdout
    assert (folder / 'render' / 'evaluation_1' / 'snapshot_5.510.png').exists()
    r = run_mtmb('render', '--from', folder, '--evaluation', 7, timeout=60)
    assert r.returncode == 1 and 'no evaluation 7' in r.stderr
    r = run_mtmb('render', '--situation-seed', 0, '--situation', 3, '--hands', 'right', '--command', 9, 9,
                 '--out', out, timeout=60)
    assert r.returncode == 1 and 'outside the bounds' in r.stderr


def test_archive_figure_shows_the_archives_and_final_postures(local, backend, tmp_path):
    import imageio.v2 as imageio
    from mtmb_ros.viz.figure import archive_figure, pick_diverse
    _, s = local
    folder = _results_folder(tmp_path / 'results', s)
    out = tmp_path / 'fig.png'
    info = archive_figure(str(folder), str(out), situations=[s.id], snapshots=2, size=(64, 64), backend=backend)
    img = imageio.imread(out)
    assert img.ndim == 3 and img.shape[1] > img.shape[0]
    # The solution first, then the best other elite; both re-simulated as logged.
    assert [(x['evaluation'], x['status']) for x in info['shown']] == [(2, 'timeout'), (3, info['shown'][1]['status'])]
    assert info['shown'][0]['fitness'] == 10.0 and info['postures'] == 2
    with pytest.raises(ValueError, match='not in'):
        archive_figure(str(folder), str(out), situations=[5], snapshots=0)
    # Diversity: among three solutions, the second pick is the one farthest from the first.
    task = {'hands': 'right', 'elites': [{'fitness': 10.0, 'cell': c, 'evaluation': i}
                                         for i, c in enumerate(([0, 4], [1, 4], [3, 1]))]}
    picks = pick_diverse([task], 2, 10.0)
    assert [e['cell'] for _, e in picks] == [[0, 4], [3, 1]]


def test_no_backend_says_what_to_install(monkeypatch):
    monkeypatch.setattr(gl, '_CHOSEN', {})
    monkeypatch.delenv('MUJOCO_GL', raising=False)
    monkeypatch.setattr(gl, 'probe', lambda backend, timeout=60.0: f'{backend}: cannot open display')
    with pytest.raises(gl.RenderUnavailable, match='apt-get install libegl1') as e:
        gl.select_backend()
    assert 'egl: cannot open display' in str(e.value) and 'osmesa: cannot open display' in str(e.value)
    monkeypatch.setenv('MUJOCO_GL', 'glfw')
    with pytest.raises(gl.RenderUnavailable, match='egl, osmesa'):
        gl.select_backend()


def test_the_demo_ends_by_rendering_the_best_elite(local, backend, tmp_path, monkeypatch):
    import io
    from mtmb_ros.cli.render import best_elite, render_demo_best
    _, s = local
    root = tmp_path / 'results'
    folder = _results_folder(root / 'mtmb-s0-1', s)
    (folder / 'summary.json').write_text('{}\n')
    config = tmp_path / 'demo.yaml'
    config.write_text(f'experiment: {{results_root: {root}}}\n')
    task, elite = best_elite(json.loads((folder / 'archives.json').read_text()))
    assert elite['evaluation'] == 2 and elite['fitness'] == 10.0
    monkeypatch.setenv('MUJOCO_GL', backend)
    out = io.StringIO()
    target = render_demo_best(str(config), since=0.0, out=out, size='64x48')
    assert target == str(folder / 'render' / 'best'), out.getvalue()
    names = sorted(os.listdir(target))
    assert 'episode.mp4' in names and sum(n.endswith('.png') for n in names) == 3
    assert 'timeout at 10.000 s' in out.getvalue()
    # Nothing to render, or the analytic family: one line, no failure.
    out = io.StringIO()
    assert render_demo_best(str(config), since=time.time() + 60, out=out) is None
    assert 'no results folder' in out.getvalue()
    config.write_text('experiment: {family: analytic}\n')
    assert render_demo_best(str(config), out=out) is None and 'no robot to render' in out.getvalue()
