"""The comparison campaign on the analytic family: its plan, shared jobs, resume, configuration and report."""

import json
import os
import shutil

import numpy as np
import pytest
from typed_json import conform

from mtmb_ros.config import config_from_dict, load_config, raw_config
from mtmb_ros.experiment import results as res
from mtmb_ros.studies.comparison import campaign, campaign_report, stats as comparison

CONFIG = {'experiment': {'situations': 3, 'budget': 60, 'family': 'analytic', 'checkpoint_every': 10},
          'compare': {'algorithms': ['mtmb', 'random', 'grid', 'grid_paper', 'taskwise'], 'replications': 2,
                      'runs': {'grid': 1, 'grid_paper': 1}, 'rule_sets': ['none', 'arm_spheres']}}


def new_campaign(out, config=CONFIG):
    camp = campaign.create_or_load(str(out), None, config)
    return campaign.ensure_situations(str(out), camp)


def run_all(out, camp):
    return [campaign.run_job((str(out), camp, j)) for j in campaign.plan(campaign.settings(camp))]


@pytest.fixture(scope='module')
def ran(tmp_path_factory):
    out = tmp_path_factory.mktemp('campaign')
    camp = new_campaign(out)
    return out, camp, run_all(out, camp)


def log(path):
    return res.read_log(os.path.join(path, res.LOG))


def test_the_plan_runs_shared_algorithms_once_for_every_rule_set():
    jobs = campaign.plan(load_config(None, CONFIG))
    names = [j.name() for j in jobs]
    assert names[:6] == ['mtmb-r0 [none]', 'random-r0 [none, arm_spheres]', 'grid-r0 [none, arm_spheres]',
                         'grid_paper-r0 [none, arm_spheres]', 'taskwise-r0 [none]', 'mtmb-r1 [none]']
    assert names[8:] == ['mtmb-r0 [arm_spheres]', 'taskwise-r0 [arm_spheres]', 'mtmb-r1 [arm_spheres]',
                         'taskwise-r1 [arm_spheres]']
    assert len(jobs) == 2 * 2 + 2 + 1 + 1 + 2 * 2
    assert [j.algorithm for j in jobs if j.label == 'grid_paper'] == ['grid']


def test_shared_jobs_record_one_episode_in_every_rule_set(ran):
    tmp_path, camp, out = ran
    assert all(r['state'] == 'done' for r in out)
    for label in ('random', 'grid'):
        a, b = log(tmp_path / 'none' / f'{label}-r0'), log(tmp_path / 'arm_spheres' / f'{label}-r0')
        assert [(r['task'], r['command'], r['fitness']) for r in a] == \
            [(r['task'], r['command'], r['fitness']) for r in b]
        assert {r['worker'] for r in a} == {campaign.SIMULATED} and {r['worker'] for r in b} == {'reused'}
        job = next(r for r in out if r['job'].startswith(f'{label}-r0'))
        assert job['simulated'] == len(a) and job['evaluations'] == 2 * len(a)
    # The paper's grids: (5 x 2) x (5 x 2) points on a both-hands task.
    rows = [r for r in log(tmp_path / 'none' / 'grid_paper-r0') if r['hands'] == 'both']
    assert rows and [len({r['command'][i] for r in rows}) for i in (1, 3)] == [2, 2]
    assert all(len({r['command'][i] for r in rows}) <= 5 for i in (0, 2))
    summaries = [res.read_json(os.path.join(tmp_path, r, f, 'summary.json')) for r in ('none', 'arm_spheres')
                 for f in ('mtmb-r0', 'taskwise-r1', 'random-r1')]
    assert all(s['state'] == 'done' and s['evaluations'] == 60 for s in summaries)


def test_a_stopped_campaign_resumes_to_the_same_logs(ran, tmp_path):
    whole, cut = ran[0], tmp_path / 'cut'
    camp = new_campaign(cut)
    jobs = campaign.plan(campaign.settings(camp))
    try:
        campaign.STOP_AT = 0.0             # every experiment stops before its first episode
        assert {campaign.run_job((str(cut), camp, j))['state'] for j in jobs[:3]} == {'stopped'}
    finally:
        campaign.STOP_AT = None
    # A shared job cut between its two folders: the second trails the first by one episode.
    rows = log(whole / 'none' / 'random-r0')
    os.makedirs(cut / 'none' / 'random-r0', exist_ok=True)
    with open(cut / 'none' / 'random-r0' / res.LOG, 'w') as f:
        f.write(json.dumps(rows[0]) + '\n')
    run_all(cut, new_campaign(cut))
    for rule in ('none', 'arm_spheres'):
        for name in sorted(os.listdir(whole / rule)):
            def key(rows):
                return [(r['ask'], r['task'], r['command'], r['fitness'], r['status'], r['cells']) for r in rows]
            assert key(log(cut / rule / name)) == key(log(whole / rule / name)), (rule, name)


def test_a_campaign_keeps_the_configuration_it_was_created_with(tmp_path):
    new_campaign(tmp_path)
    other = json.loads(json.dumps(CONFIG))
    other['experiment']['budget'] = 80
    with pytest.raises(ValueError, match='another configuration'):
        campaign.create_or_load(str(tmp_path), None, other)
    bad = json.loads(json.dumps(CONFIG))
    bad['compare']['rule_sets'] = ['none', 'elbows']
    with pytest.raises(ValueError, match='compare.rule_sets'):
        campaign.create_or_load(str(tmp_path / 'bad'), None, bad)
    bad['compare'].update(rule_sets=['none'], runs={'cmaes': 2})
    with pytest.raises(ValueError, match='compare.runs'):
        campaign.create_or_load(str(tmp_path / 'bad'), None, bad)


def test_the_report_recounts_the_logs(ran, tmp_path_factory):
    tmp_path, camp, _ = ran
    pub = tmp_path_factory.mktemp('published')
    cmps = campaign_report.report(str(tmp_path), camp, publish=str(pub))
    assert set(cmps) == {'none', 'arm_spheres'}
    for rule, cmp in cmps.items():
        assert cmp['rule_set'] == rule and cmp['tasks'] == 6
        for label, row in cmp['algorithms'].items():
            for k, name in enumerate(row['folders']):
                again = comparison.recount(log(tmp_path / rule / name), 6, 10.0)
                assert again['tasks_solved_pct'] == pytest.approx(row['tasks_solved_pct'][k])
            # Runs that solved each task: summed over the tasks, the tasks each run solved.
            solved = [comparison.recount(log(tmp_path / rule / f), 6, 10.0)['tasks_solved_pct'] * 6 / 100
                      for f in row['folders']]
            assert sum(cmp['per_task']['solved_by'][label]) == pytest.approx(sum(solved))
            assert cmp['per_task']['runs'][label] == len(row['folders'])
            assert sum(cmp['per_task']['cells'][label]) == pytest.approx(
                sum(comparison.recount(log(tmp_path / rule / f), 6, 10.0)['solutions'] for f in row['folders'])
                / len(row['folders']))
        assert set(cmp['effect_sizes']['tasks_solved_pct']) == {'random', 'grid', 'grid_paper', 'taskwise'}
        # The hand sets' halves add up to the whole: 3 right-hand and 3 both-hands tasks.
        bh = cmp['per_task']['by_hands']
        for label, row in cmp['algorithms'].items():
            halves = [bh[h]['statistics'][label]['tasks_solved_pct']['mean'] * bh[h]['tasks']
                      for h in ('right', 'both')]
            assert sum(halves) / 6 == pytest.approx(np.mean(row['tasks_solved_pct']))
        assert set(bh['both']['tests']['tasks_solved_pct']) == {'random', 'grid', 'grid_paper', 'taskwise'}
        for name in (f'comparison-{rule}.json', f'comparison-{rule}.md', f'comparison-{rule}.png',
                     f'density-{rule}.png', f'{rule}/mtmb-r1/evaluations.jsonl.gz', campaign.CAMPAIGN):
            assert os.path.isfile(pub / name), name


def test_by_hands_splits_the_metrics_by_the_tasks_hand_set():
    # Two runs of two algorithms on 4 tasks (right, both, right, both): solution cells per run and task.
    counts = {'mtmb': np.array([[2, 4, 0, 2], [1, 6, 0, 0]]), 'random': np.array([[0, 1, 0, 0], [3, 0, 1, 0]])}
    bh = campaign_report.by_hands(counts)
    assert bh['right']['tasks'] == bh['both']['tasks'] == 2
    st = bh['right']['statistics']
    assert st['mtmb']['tasks_solved_pct']['mean'] == st['random']['tasks_solved_pct']['mean'] == 50.0
    assert st['mtmb']['solutions_per_solved_task']['mean'] == 1.5         # (2 / 1 + 1 / 1) / 2
    assert st['random']['solutions_per_solved_task'] == comparison.describe([2.0])   # run 1 solved none
    both = bh['both']['statistics']
    assert both['mtmb']['tasks_solved_pct']['mean'] == 75.0 and both['mtmb']['solutions_per_solved_task']['mean'] == 4.5
    assert both['random']['solutions_per_solved_task']['n'] == 1      # its second run solved no both-hands task
    assert bh['both']['tests']['tasks_solved_pct']['random']['n'] == [2, 2]
    assert campaign_report.hands_table(bh)[2].startswith('| right (2 tasks) | MTMB-MAP-Elites | 50.0 +- 0.0')


def test_cliffs_delta():
    assert campaign_report.cliffs_delta([3, 4], [1, 2]) == 1.0
    assert campaign_report.cliffs_delta([1, 2], [1, 2]) == 0.0
    assert campaign_report.cliffs_delta([1, None], [2]) == -1.0
    assert campaign_report.cliffs_delta([None], [2]) is None


def test_a_published_campaign_restores_and_resumes_without_running_anything_again(ran, tmp_path):
    whole, camp, _ = ran
    campaign_report.publish_to(str(whole), camp, str(tmp_path / 'pub'))
    restored = campaign_report.restore(str(tmp_path / 'pub'), str(tmp_path / 'again'))
    assert len(restored) == len(campaign_report.started(str(whole), camp))
    again = campaign.create_or_load(str(tmp_path / 'again'), None)
    out = run_all(tmp_path / 'again', again)
    assert {r['state'] for r in out} == {'done'} and sum(r['simulated'] for r in out) == 0
    for f in campaign_report.started(str(whole), camp):
        rel = os.path.relpath(f, whole)
        assert log(tmp_path / 'again' / rel) == log(f), rel


def test_the_stability_check_samples_reruns_once_and_resumes(ran, tmp_path):
    from mtmb_ros.studies.comparison import campaign_stability as stab
    whole, camp, _ = ran
    raw = json.loads(json.dumps(camp['config']))
    raw['compare']['stability_sample'] = 2
    camp = dict(camp, config=raw)
    done = campaign_report.finished(str(whole), camp)
    todo = stab.plan(done, config_from_dict(raw))
    assert all(len(keys) <= 2 for by in todo.values() for keys in by.values())
    calls = []

    def fake_imap(fn, jobs):          # the episodes themselves: every other one falls at 12 s
        for _raw, _meta, rule, key, t_long in jobs:
            calls.append((rule, key))
            yield {'situation': key[0], 'hands': key[1], 'command': list(key[2]), 'status': 'fall',
                   'fitness': 12.0 if len(calls) % 2 else t_long, 'event': 'fall at 12 s', 'wall_time': 0.0}
    out = stab.check(str(tmp_path), camp, done, fake_imap)
    distinct = {r: {k for ks in by.values() for k in ks} for r, by in todo.items()}
    assert calls and sorted(calls) == sorted((r, k) for r, ks in distinct.items() for k in ks)   # once per rule
    for rule, st in out.items():
        for label, d in st['by_label'].items():
            assert d['rerun'] == len(todo[rule][label]) and d['fell'] <= d['rerun']
            assert d['distinct_solutions'] == len(stab.solutions(done[rule][label], 10.0))
    calls.clear()
    stab.check(str(tmp_path), camp, done, fake_imap)
    assert calls == []                 # resumed: nothing runs again
    assert stab.load(str(tmp_path), 'none')['by_label'] == out['none']['by_label']
    assert stab.describe(stab.load(str(tmp_path), 'none'))[2].startswith('| algorithm |')
    # Published and restored with the campaign: a resumed check elsewhere runs nothing again either.
    campaign_report.publish_to(str(tmp_path), camp, str(tmp_path / 'pub'))
    assert os.path.isfile(tmp_path / 'pub' / 'stability-none.json')
    campaign_report.restore(str(tmp_path / 'pub'), str(tmp_path / 'again'))
    stab.check(str(tmp_path / 'again'), camp, done, fake_imap)
    assert calls == []


def test_a_rerun_is_the_episode_with_the_longer_timeout(tmp_path):
    from mtmb_ros.studies.comparison import campaign_stability as stab
    raw = raw_config(None, {'experiment': {'situations': 1}})
    camp = campaign.ensure_situations(str(tmp_path), {'requested': {}, 'config': raw, 'situations': [], 'created': ''})
    d = stab.rerun((campaign.settings(camp), camp['situations'], 'none', (0, 'right', (0.0, 1.0)), 10.5))
    assert set(d) == {'situation', 'hands', 'command', 'fitness', 'status', 'event', 'wall_time'}
    assert d['fitness'] <= 10.5 and (d['status'] == 'timeout') == (d['fitness'] == 10.5)
    assert d['status'] in d['event'] or d['status'] == 'timeout'


def test_the_files_are_the_documents_their_types_say(ran, tmp_path):
    # campaign.json, provenance.json, the stability files and the reports, read back, against their TypedDicts.
    from mtmb_ros.studies.comparison import campaign_stability as stab, documents as doc
    whole, camp, out = ran
    for r in out:
        conform(r, doc.JobResult)
    shutil.copytree(whole, tmp_path / 'c')
    c = str(tmp_path / 'c')
    size = campaign.estimate(c, campaign.settings(camp), 2)
    campaign.record_elapsed(c, campaign.record_run(c, 2, size), 3.0)
    campaign.record_elapsed(c, campaign.record_run(c, 2, None), 4.0)
    done = campaign_report.finished(c, camp)

    def fake_imap(fn, jobs):          # every other re-run falls at 12 s
        for k, (_cfg, _meta, _rule, key, t_long) in enumerate(jobs):
            yield {'situation': key[0], 'hands': key[1], 'command': list(key[2]), 'fitness': 12.0 if k % 2 else t_long,
                   'status': 'fall' if k % 2 else 'timeout', 'event': 'fall at 12 s', 'wall_time': 0.5}
    checked = stab.check(c, camp, done, fake_imap)
    campaign_report.report(c, camp)
    conform(size, doc.Estimate)
    conform(res.read_json(os.path.join(c, campaign.CAMPAIGN)), doc.CampaignJson)
    conform(res.read_json(os.path.join(c, campaign.PROVENANCE)), doc.Provenance)
    for rule in ('none', 'arm_spheres'):
        conform(checked[rule], doc.StabilitySummary)
        conform(res.read_json(os.path.join(c, f'stability-{rule}.json')), doc.StabilityFile)
        conform(stab.load(c, rule), doc.StabilityReport)
        cmp = res.read_json(os.path.join(c, f'comparison-{rule}.json'))
        conform(cmp, doc.CampaignComparison)
        assert cmp['decision'] and cmp['transfer'] and cmp['stability']['by_label']     # every part was checked
