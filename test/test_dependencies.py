# Copyright 2026 ship_los_mpc maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
The suite and the package import only what a ROS installation declared for them.

On a ROS installation, ``rosdep install`` gives what package.xml declares and pip the
runtime requirements without rosdep keys; ``make colcon-test`` stands in for that with
requirements.txt, requirements-ros.txt and requirements-test-declared.txt. A module-level
import of anything else stops pytest collecting the file, and ``colcon test`` reports an
error. So: what those files provide (with their own dependencies) may be imported anywhere;
a pip-only test dependency (``conftest.PIP_ONLY``) only inside a function or an
``except ImportError`` guard, in tests marked ``@needs``; nothing else.
"""

import ast
from importlib import metadata
from pathlib import Path
import sys

from conftest import PIP_ONLY
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

REPO = Path(__file__).resolve().parent.parent
#: The Python environment of the ROS path (make colcon-test), as requirement files.
DECLARED = ('requirements.txt', 'requirements-ros.txt', 'requirements-test-declared.txt')
SOURCES = sorted((REPO / 'test').glob('*.py')) + sorted((REPO / 'ship_los_mpc').rglob('*.py'))
LOCAL = {'ship_los_mpc'} | {path.stem for path in (REPO / 'test').glob('*.py')}


def requirements(path: Path) -> list[Requirement]:
    """Return the requirements of a requirements file, following ``-r`` includes."""
    found = []
    for line in path.read_text().splitlines():
        line = line.split('#', 1)[0].strip()
        if line.startswith('-r '):
            found += requirements(path.parent / line[3:].strip())
        elif line:
            found.append(Requirement(line))
    return found


def provided_distributions() -> set[str]:
    """Return the distributions the declared files install, with their dependencies."""
    todo = [r for name in DECLARED for r in requirements(REPO / name)]
    seen: set[tuple[str, frozenset]] = set()
    while todo:
        requirement = todo.pop()
        key = (canonicalize_name(requirement.name), frozenset(requirement.extras))
        if key in seen:
            continue
        seen.add(key)
        try:
            requires = metadata.distribution(requirement.name).requires or []
        except metadata.PackageNotFoundError:
            continue  # an optional dependency that is not installed here
        extras = requirement.extras or {''}
        for text in requires:
            dependency = Requirement(text)
            if dependency.marker is None or any(
                    dependency.marker.evaluate({'extra': extra}) for extra in extras):
                todo.append(dependency)
    return {name for name, _ in seen}


def provided_modules() -> set[str]:
    """Return the top-level modules of the provided distributions."""
    provided = provided_distributions()
    return {module for module, distributions in metadata.packages_distributions().items()
            if any(canonicalize_name(d) in provided for d in distributions)}


def imports(tree: ast.Module):
    """Yield (top-level module, line, deferred) of each absolute import in ``tree``."""
    def visit(node, deferred):
        for child in ast.iter_child_nodes(node):
            inner = deferred or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                   ast.Lambda))
            if isinstance(child, ast.Try) and any(
                    isinstance(h.type, ast.Name)
                    and h.type.id in ('ImportError', 'ModuleNotFoundError')
                    for h in child.handlers):
                inner = True
            if isinstance(child, ast.Import):
                for alias in child.names:
                    yield alias.name.split('.')[0], child.lineno, deferred
            elif isinstance(child, ast.ImportFrom) and child.level == 0:
                yield child.module.split('.')[0], child.lineno, deferred
            yield from visit(child, inner)
    yield from visit(tree, False)


def test_every_import_is_declared_or_a_skipped_pip_only_dependency():
    allowed = provided_modules() | LOCAL | set(sys.stdlib_module_names) | {'__future__'}
    problems = []
    for path in SOURCES:
        for module, line, deferred in imports(ast.parse(path.read_text(), str(path))):
            where = f'{path.relative_to(REPO)}:{line}'
            if module in allowed:
                continue
            if module not in PIP_ONLY:
                problems.append(f'{where}: {module} is neither declared (package.xml and '
                                f'{", ".join(DECLARED)}) nor in conftest.PIP_ONLY')
            elif not deferred:
                problems.append(f'{where}: pip-only {module} is imported at module level '
                                '(import it in the test, marked @needs)')
    assert not problems, '\n'.join(problems)


def test_pip_only_dependencies_are_not_declared():
    # A module both declared and in PIP_ONLY would make its tests skip for nothing.
    assert set(PIP_ONLY) & provided_modules() == set()
    pinned = {canonicalize_name(r.name) for r in requirements(REPO / 'requirements-test.txt')}
    assert {canonicalize_name(d) for d in PIP_ONLY.values()} <= pinned
