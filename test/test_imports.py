"""The import graph of ``mtmb_ros``: no cycle, no upward import, no ROS in the core, no runtime import of the studies.

Every import statement counts, wherever it is (module level, inside a function, under ``TYPE_CHECKING``): a
deferred import hides a cycle from Python, not from the reader. The graph is read from the source with
``ast``; nothing is imported.
"""

import ast
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE = os.path.join(ROOT, 'mtmb_ros')
#: Packages and modules that must work without ROS (the functional core; the nodes and the CLI are the shell).
CORE = ('mtmb_ros.robot', 'mtmb_ros.sim', 'mtmb_ros.control', 'mtmb_ros.scenario', 'mtmb_ros.qd',
        'mtmb_ros.experiment', 'mtmb_ros.viz', 'mtmb_ros.reflex', 'mtmb_ros.config', 'mtmb_ros.launch_config',
        'mtmb_ros.params', 'mtmb_ros.ros_env', 'mtmb_ros.studies.comparison', 'mtmb_ros.studies.reflex')
#: The layers of the package, from the bottom up: a module imports from its own layer or the ones below, never
#: from a layer above (a package stands for all its modules). Every module of the package is in one of them.
LAYERS = (
    ('mtmb_ros', 'mtmb_ros.params', 'mtmb_ros.procs', 'mtmb_ros.ros_env', 'mtmb_ros.statuses', 'mtmb_ros.msg_yaml'),
    ('mtmb_ros.robot',),
    ('mtmb_ros.control', 'mtmb_ros.sim'),
    ('mtmb_ros.scenario',),
    ('mtmb_ros.qd',),
    ('mtmb_ros.config', 'mtmb_ros.experiment_config', 'mtmb_ros.launch_config'),
    ('mtmb_ros.experiment',),
    ('mtmb_ros.reflex', 'mtmb_ros.viz'),
    ('mtmb_ros.bag', 'mtmb_ros.nodes'),
    ('mtmb_ros.cli',),
    ('mtmb_ros.studies',),
)
#: The study code of the benches (the top layer): no module outside it imports it.
STUDIES = 'mtmb_ros.studies'
ROS = ('rclpy', 'rcl_interfaces', 'mtmb_interfaces', 'rosgraph_msgs', 'sensor_msgs', 'std_msgs', 'geometry_msgs',
       'visualization_msgs')


def modules():
    """Return {dotted name: path} of every module of the package (a package is its ``__init__.py``)."""
    found = {}
    for folder, dirs, files in os.walk(PACKAGE):
        dirs[:] = [d for d in dirs if d != '__pycache__']
        for f in files:
            if f.endswith('.py'):
                parts = os.path.relpath(os.path.join(folder, f), ROOT)[:-3].split(os.sep)
                if parts[-1] == '__init__':
                    parts = parts[:-1]
                found['.'.join(parts)] = os.path.join(folder, f)
    return found


def imported_names(name, path):
    """Return (module, names) of every import of ``name``: ``import m`` gives (m, []), ``from m import x`` (m, [x]).

    Relative imports are resolved against the package of ``name``.
    """
    tree = ast.parse(open(path, encoding='utf-8').read(), path)
    package = name if path.endswith('__init__.py') else name.rpartition('.')[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, []) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                parts = package.split('.')
                base = '.'.join(parts[:len(parts) - (node.level - 1)] + ([base] if base else []))
            out.append((base, [a.name for a in node.names]))
    return out


def graph():
    """Return {module: set of project modules it imports}."""
    mods = modules()
    edges = {}
    for name, path in mods.items():
        targets = set()
        for base, names in imported_names(name, path):
            # ``from pkg import mod`` imports the module pkg.mod; ``from mod import func`` the module mod.
            subs = [f'{base}.{n}' for n in names if f'{base}.{n}' in mods]
            targets.update(subs)
            if len(subs) < len(names) or not names:
                while base and base not in mods:
                    base = base.rpartition('.')[0]
                if base:
                    targets.add(base)
        targets.discard(name)
        edges[name] = targets
    return edges


def find_cycle(edges):
    """Return one import cycle as a list of modules (first == last), or None."""
    state, stack = {}, []       # state: 1 on the current path, 2 done

    def visit(m):
        state[m] = 1
        stack.append(m)
        for t in sorted(edges[m]):
            if state.get(t) == 1:
                return stack[stack.index(t):] + [t]
            if t not in state:
                found = visit(t)
                if found:
                    return found
        stack.pop()
        state[m] = 2
        return None
    for m in sorted(edges):
        if m not in state:
            found = visit(m)
            if found:
                return found
    return None


def unit_of(name, layers=LAYERS):
    """Return (layer index, entry) of module ``name`` in ``layers``: its longest listed prefix, or (None, None)."""
    found = (None, None)
    for i, layer in enumerate(layers):
        for unit in layer:
            if (name == unit or name.startswith(unit + '.')) and len(unit) > len(found[1] or ''):
                found = (i, unit)
    return found


def layer_of(name, layers=LAYERS):
    """Return the index in ``layers`` of the layer of module ``name``, or None."""
    return unit_of(name, layers)[0]


def upward_imports(edges, layers=LAYERS):
    """Return the sorted (importer, imported) pairs where the imported module is in a higher layer."""
    return sorted((m, t) for m, targets in edges.items() for t in targets
                  if layer_of(t, layers) is not None and layer_of(m, layers) is not None
                  and layer_of(t, layers) > layer_of(m, layers))


def test_the_cycle_finder_finds_one():
    assert find_cycle({'a': {'b'}, 'b': {'c'}, 'c': {'a'}, 'd': set()}) == ['a', 'b', 'c', 'a']
    assert find_cycle({'a': {'b'}, 'b': set(), 'c': {'a', 'b'}}) is None


def test_the_graph_sees_deferred_and_relative_imports():
    edges = graph()
    assert 'mtmb_ros.scenario.episode' in edges['mtmb_ros.experiment.situations']    # inside a function
    assert 'mtmb_ros.experiment.results' in edges['mtmb_ros.experiment.situations']  # from . import results


def test_no_import_cycle_in_mtmb_ros():
    cycle = find_cycle(graph())
    assert cycle is None, 'import cycle: ' + ' -> '.join(cycle)


def test_the_layer_check_finds_an_upward_import():
    layers = (('p.low',), ('p.mid', 'p.side'), ('p',))
    assert layer_of('p.low.x', layers) == 0 and layer_of('p.other', layers) == 2 and layer_of('q', layers) is None
    edges = {'p.low.a': {'p.mid.b'}, 'p.mid.b': {'p.low.a', 'p.side'}, 'p.side': set(), 'p.c': {'p.mid.b'}}
    assert upward_imports(edges, layers) == [('p.low.a', 'p.mid.b')]


def test_every_module_is_in_a_layer():
    """A new package or top-level module is placed in LAYERS (else it would pass as the root package's layer)."""
    loose = sorted(m for m in modules() if m != 'mtmb_ros' and unit_of(m)[1] in (None, 'mtmb_ros'))
    assert not loose, f'modules in no layer (add them or their package to LAYERS): {loose}'


def test_no_upward_import_between_layers():
    up = upward_imports(graph())
    assert not up, 'imports of a higher layer:\n' + '\n'.join(
        f'{m} (layer {layer_of(m)}) -> {t} (layer {layer_of(t)})' for m, t in up)


def study_imports(edges, studies=STUDIES):
    """Return the sorted (importer, imported) pairs where a module outside ``studies`` imports one inside."""
    def inside(m):
        return m == studies or m.startswith(studies + '.')
    return sorted((m, t) for m, targets in edges.items() for t in targets if inside(t) and not inside(m))


def test_the_studies_check_finds_a_runtime_import_of_a_study():
    edges = {'p.studies.a': {'p.studies.b', 'p.core'}, 'p.studies.b': {'p.core'}, 'p.core': set(),
             'p.node': {'p.studies'}, 'p.cli': {'p.studies.a'}, 'p.studiesx': {'p.core'}}
    assert study_imports(edges, 'p.studies') == [('p.cli', 'p.studies.a'), ('p.node', 'p.studies')]


def test_no_module_outside_the_studies_imports_them():
    """The runtime (the CLI, the nodes, the experiment loop, ...) runs without the benches' study code."""
    bad = study_imports(graph())
    assert not bad, 'modules outside mtmb_ros.studies that import it:\n' + '\n'.join(f'{m} -> {t}' for m, t in bad)


def test_the_core_imports_no_ros():
    mods = modules()
    bad = []
    for name, path in sorted(mods.items()):
        if any(name == c or name.startswith(c + '.') for c in CORE):
            ros = sorted({base for base, _ in imported_names(name, path) if base.split('.')[0] in ROS})
            if ros:
                bad.append(f'{name}: {", ".join(ros)}')
    assert not bad, 'core modules that import ROS:\n' + '\n'.join(bad)


def test_no_test_module_imports_a_conftest():
    """Every conftest.py is the module ``conftest``: which one an import gets depends on what pytest collected."""
    bad = []
    for folder, dirs, files in os.walk(os.path.join(ROOT, 'test')):
        dirs[:] = [d for d in dirs if d != '__pycache__']
        for f in files:
            if f.endswith('.py'):
                path = os.path.join(folder, f)
                if any(base.split('.')[0] == 'conftest' for base, _ in imported_names('test', path)):
                    bad.append(os.path.relpath(path, ROOT))
    assert not bad, f'import the helpers from ros_session instead: {bad}'


def test_test_modules_have_unique_names():
    """The test folders are not packages: pytest imports each test file by its base name, so two must differ."""
    seen = {}
    for folder, dirs, files in os.walk(os.path.join(ROOT, 'test')):
        dirs[:] = [d for d in dirs if d != '__pycache__']
        for f in files:
            if f.startswith('test_') and f.endswith('.py'):
                seen.setdefault(f, []).append(os.path.relpath(os.path.join(folder, f), ROOT))
    clashes = {f: paths for f, paths in seen.items() if len(paths) > 1}
    assert not clashes, f'test modules of the same name (collection fails): {clashes}'
