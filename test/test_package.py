"""The package as colcon installs it: ament index, executables, metadata and lint."""

import os
import pathlib
import subprocess
import sys
import xml.etree.ElementTree as ElementTree

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_package_xml_is_format_3_ament_python():
    tree = ElementTree.parse(ROOT / 'package.xml').getroot()
    assert tree.get('format') == '3'
    assert tree.findtext('name') == 'blockroots_ros'
    assert tree.find('export').findtext('build_type') == 'ament_python'
    depends = {element.text for element in tree.iter('exec_depend')}
    assert {'rclpy', 'std_msgs', 'sensor_msgs'} <= depends


def test_core_never_imports_rclpy():
    offenders = [str(path.relative_to(ROOT)) for path in (ROOT / 'blockroots_ros/core').rglob(
        '*.py') if 'rclpy' in path.read_text()]
    assert offenders == []


def test_core_imports_without_ros():
    code = ('import sys, blockroots_ros.core; '
            "sys.exit(1 if any(m.startswith('rclpy') for m in sys.modules) else 0)")
    subprocess.run([sys.executable, '-c', code], check=True, cwd=ROOT)


def _installed_prefix():
    ament_index = pytest.importorskip('ament_index_python')
    if 'AMENT_PREFIX_PATH' not in os.environ:
        pytest.fail('AMENT_PREFIX_PATH is not set: run the tests with `make test`')
    try:
        return pathlib.Path(ament_index.get_package_prefix('blockroots_ros'))
    except ament_index.PackageNotFoundError:
        pytest.fail('blockroots_ros is not in the ament index: run `make build` first')


def test_ament_index_finds_the_package_and_its_share():
    prefix = _installed_prefix()
    from ament_index_python.packages import get_package_share_directory
    share = pathlib.Path(get_package_share_directory('blockroots_ros'))
    assert (share / 'package.xml').is_file()
    assert share.parent.parent == prefix


def test_executable_runs_the_way_ros2_run_finds_it():
    executable = _installed_prefix() / 'lib' / 'blockroots_ros' / 'paper_tables'
    assert executable.is_file() and os.access(executable, os.X_OK)
    result = subprocess.run([str(executable)], capture_output=True, text=True, timeout=120,
                            check=True)
    assert 'Example 1' in result.stdout and 'Example 3' in result.stdout


def test_lint_is_clean():
    ruff = pytest.importorskip('ruff')
    del ruff
    result = subprocess.run([sys.executable, '-m', 'ruff', 'check', '.'], cwd=ROOT,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_core_exports_its_public_names_once():
    import blockroots_ros.core as core

    assert len(core.__all__) == len(set(core.__all__))
    assert [name for name in core.__all__ if not hasattr(core, name)] == []
    # the engine and the plants come from the package itself, as the README's examples do
    for name in ('SelfTuningController', 'DesiredRoots', 'two_link_robot', 'choose_solvents',
                 'simulate', 'StateSpacePlant'):
        assert name in core.__all__


def test_the_package_raises_only_its_own_error_types():
    """Errors are the subclasses of ValueError and TypeError in core.exceptions, so that a
    caller can tell a bad setting from a bug; builtin ones may only be caught and chained."""
    import ast

    import blockroots_ros.core.exceptions as exceptions

    builtin = {'ValueError', 'TypeError', 'RuntimeError', 'Exception', 'AssertionError'}
    offenders = []
    for path in sorted((ROOT / 'blockroots_ros').rglob('*.py')):
        if path.name in ('demo.py',):  # the demo's own failures end it with exit code 1
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Raise) and isinstance(node.exc, ast.Call) \
                    and isinstance(node.exc.func, ast.Name) and node.exc.func.id in builtin:
                offenders.append(f'{path.relative_to(ROOT)}:{node.lineno} {node.exc.func.id}')
            if isinstance(node, ast.Assert):
                offenders.append(f'{path.relative_to(ROOT)}:{node.lineno} assert')
    assert offenders == []
    for name in exceptions.__all__:
        kind = getattr(exceptions, name)
        assert issubclass(kind, (ValueError, TypeError, UserWarning)), name


def test_a_setting_out_of_range_is_a_parameter_error():
    from blockroots_ros.core import ParameterError, RecursiveArmax, whiteness_test

    with pytest.raises(ParameterError, match=r'forgetting must be a number in \[0.5, 1\], got 2'):
        RecursiveArmax(2, 2, order=2, forgetting=2)
    with pytest.raises(ParameterError, match='lags must be a positive integer, got 0'):
        whiteness_test([[0.0]] * 50, lags=0)


def core_public_functions():
    """``(module, qualified name, ast node, is_method)`` of every function in a core module's
    ``__all__`` and every public method (and ``__init__``) of a class in it."""
    import ast

    for path in sorted((ROOT / 'blockroots_ros/core').glob('*.py')):
        tree = ast.parse(path.read_text())
        public = set()
        for statement in tree.body:
            if isinstance(statement, ast.Assign) and any(
                    getattr(target, 'id', None) == '__all__' for target in statement.targets):
                public = {element.value for element in statement.value.elts}
        for statement in tree.body:
            if isinstance(statement, ast.FunctionDef) and statement.name in public:
                yield path.name, statement.name, statement, False
            if isinstance(statement, ast.ClassDef) and statement.name in public:
                for method in statement.body:
                    if isinstance(method, ast.FunctionDef) and (
                            not method.name.startswith('_') or method.name == '__init__'):
                        yield path.name, f'{statement.name}.{method.name}', method, True


def test_the_cores_public_functions_carry_type_hints():
    missing = []
    for module, name, function, _ in core_public_functions():
        arguments = [argument for argument in function.args.args + function.args.kwonlyargs
                     if argument.arg not in ('self', 'cls')]
        unannotated = [argument.arg for argument in arguments if argument.annotation is None]
        if unannotated or (function.returns is None and not name.endswith('__init__')):
            missing.append(f'{module}: {name} {unannotated or "return"}')
    assert missing == []


def test_the_cores_public_functions_document_their_parameters():
    """numpydoc: every public function and method of the core that takes arguments has a
    Parameters section (constructors and properties document theirs in the class)."""
    import ast

    undocumented = []
    for module, name, function, is_method in core_public_functions():
        decorators = {getattr(decorator, 'attr', getattr(decorator, 'id', ''))
                      for decorator in function.decorator_list}
        if name.endswith('__init__') or decorators & {'property', 'setter'}:
            continue
        if function.args.args[int(is_method):] + function.args.kwonlyargs \
                and 'Parameters\n' not in (ast.get_docstring(function) or ''):
            undocumented.append(f'{module}: {name}')
    assert undocumented == []
