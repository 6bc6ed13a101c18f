"""Gymnasium is an optional extra: the core imports, runs and lists plugins without it, and
the ``gym`` environment then says in one line what to install."""

import subprocess
import sys

# Blocks the import of gymnasium (a None entry in sys.modules makes `import gymnasium` fail).
_WITHOUT_GYM = "import sys; sys.modules['gymnasium'] = None\n"


def _python(code: str, block: bool = True):
    return subprocess.run([sys.executable, "-c", (_WITHOUT_GYM if block else "") + code], capture_output=True,
                          text=True, timeout=120)


def test_the_core_works_without_gymnasium():
    p = _python("import arlkit, arlkit.cli\n"
                "from arlkit import make_problem, make_agent_config, run\n"
                "print(run(make_problem('late-fork:n=2', episodes=3), make_agent_config('optimal')).total_return)\n"
                "raise SystemExit(arlkit.cli.main(['run', '--env', 'gym:id=FrozenLake-v1', '--agent', 'random']))")
    assert p.returncode == 2, p.stderr
    assert p.stdout.strip() == "3.0"
    assert p.stderr.strip() == "arlkit: error: gym: needs Gymnasium, the optional extra: pip install 'arlkit[gym]'"
    # Even where it is installed, loading the registry does not import it.
    loaded = _python("import arlkit, arlkit.cli; from arlkit.registry import get_registry; get_registry(); "
                     "import sys; print('gymnasium' in sys.modules)", block=False)
    assert loaded.stdout.strip() == "False", loaded.stderr
