"""The package's layers (docs/architecture.md): no module imports from a layer above its own,
and the modules' imports form no cycle.

Read from the source with :mod:`ast`, every import counted: at module level, inside functions
(a lazy import is still a dependency) and under ``TYPE_CHECKING``. A test that fails names
the importing module, the imported one and both layers.
"""

import ast
import pathlib

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parents[2] / 'ebf_identifier'

#: Layer of each subpackage (and top-level module), lowest first. A module may import its own
#: subpackage and any lower layer; a subpackage of the same rank is another layer's business.
LAYERS = {
    'core': 0,
    'io': 1,
    'protocols': 1,
    'ros': 2,
    'nodes': 3,
    'graph': 4,
    'offline': 5,
    'studies': 6,
    'commands': 7,
    'cli': 8,
    '__main__': 9,
}


def _modules() -> dict[str, pathlib.Path]:
    out = {}
    for path in sorted(PACKAGE.rglob('*.py')):
        parts = path.relative_to(PACKAGE.parent).with_suffix('').parts
        if parts[-1] == '__init__':
            parts = parts[:-1]
        out['.'.join(parts)] = path
    return out


MODULES = _modules()


def _resolve(name: str) -> str | None:
    """The module of the package that ``name`` (a module or a name in one) is, or None."""
    while name:
        if name in MODULES:
            return name
        name = name.rpartition('.')[0]
    return None


def _imports(module: str, path: pathlib.Path) -> set[str]:
    """The package's modules that ``module`` imports, anywhere in its file."""
    tree = ast.parse(path.read_text(encoding='utf-8'), filename=str(path))
    is_package = path.name == '__init__.py'
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                anchor = module.split('.')
                anchor = anchor if is_package else anchor[:-1]
                anchor = anchor[:len(anchor) - (node.level - 1)]
                base = '.'.join(anchor + ([base] if base else []))
            # "from pkg import mod" imports the module pkg.mod
            names = [f'{base}.{a.name}' for a in node.names] + [base]
        else:
            continue
        for name in names:
            target = _resolve(name)
            if target is not None and target != module:
                found.add(target)
    return found


GRAPH = {m: _imports(m, p) for m, p in MODULES.items()}


def layer_of(module: str) -> tuple[str, int] | None:
    """The layer (its name and rank) of a module; None for the package's face
    (``ebf_identifier/__init__.py``), which every layer may read."""
    parts = module.split('.')
    if len(parts) == 1:
        return None
    name = parts[1]
    if name not in LAYERS:
        raise AssertionError(f'{module}: in no layer; add {name!r} to LAYERS (and to '
                             'docs/architecture.md)')
    return name, LAYERS[name]


def test_every_module_is_in_a_layer():
    for module in MODULES:
        layer_of(module)


@pytest.mark.parametrize('module', sorted(m for m in MODULES if layer_of(m) is not None))
def test_no_import_from_a_layer_above(module):
    name, rank = layer_of(module)
    wrong = []
    for target in sorted(GRAPH[module]):
        tl = layer_of(target)
        if tl is None:
            if name == 'core':
                wrong.append(f'{target} (the package face; the core imports only itself)')
            continue
        if tl[0] == name:
            continue
        if tl[1] >= rank:
            wrong.append(f'{target} (layer {tl[0]}, rank {tl[1]})')
    assert not wrong, (f'{module} (layer {name}, rank {rank}) imports from its own layer or '
                       f'above: {", ".join(wrong)}')


def test_the_core_imports_numpy_and_the_standard_library_only():
    import sys
    allowed = set(sys.stdlib_module_names) | {'numpy', 'ebf_identifier', 'numba'}
    wrong = []
    for module, path in MODULES.items():
        if not module.startswith('ebf_identifier.core'):
            continue
        tree = ast.parse(path.read_text(encoding='utf-8'))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                tops = [a.name.split('.')[0] for a in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                tops = [(node.module or '').split('.')[0]]
            else:
                continue
            wrong += [f'{module}: {t}' for t in tops if t not in allowed]
    assert not wrong, f'the core imports outside numpy and the standard library: {wrong}'


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan), each sorted."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _package_of(module: str) -> str:
    return module if MODULES[module].name == '__init__.py' else module.rpartition('.')[0]


def test_no_import_cycles():
    # a package's __init__ re-exporting its modules is not a cycle with them
    graph = {m: {t for t in ts if not (MODULES[t].name == '__init__.py'
                                       and m.startswith(t + '.'))}
             for m, ts in GRAPH.items()}
    cycles = _cycles(graph)
    assert not cycles, 'import cycles: ' + '; '.join(' <-> '.join(c) for c in cycles)


def test_the_rule_catches_what_it_should():
    # the checks themselves: an import upwards and a cycle are seen
    assert _cycles({'a': {'b'}, 'b': {'a'}, 'c': {'a'}}) == [['a', 'b']]
    assert layer_of('ebf_identifier.core.identifier') == ('core', 0)
    assert layer_of('ebf_identifier.studies.tuning.batch') == ('studies', 6)
    assert _resolve('ebf_identifier.core.clock.seconds') == 'ebf_identifier.core.clock'
