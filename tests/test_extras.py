"""Every optional extra, when missing, is one line naming `pip install 'rubikbot[extra]'`, exit 2."""

import os
import subprocess
import sys

import pytest

from rubikbot.extras import MissingExtra, require


def test_require_imports_or_names_the_extra():
    assert require("json", "none", "x", "y").dumps([]) == "[]"
    with pytest.raises(MissingExtra, match=r"^the thing needs Foo: pip install 'rubikbot\[robot\]'$"):
        require("rubikbot_no_such_module", "robot", "the thing", "Foo")


@pytest.mark.parametrize("module, args, extra", [
    ("distributed", ["simulate", "R U", "--cluster", "local"], "rubikbot[cluster]"),
    ("pyarrow", ["study", "S", "-o", "r.parquet"], "rubikbot[parquet]"),
    ("matplotlib", ["simulate", "R U", "--plot", "p.png"], "rubikbot[plot]"),
    ("imageio", ["simulate", "R U", "--backend", "pybullet", "--video", "v.gif"], "rubikbot[video]"),
    ("imageio_ffmpeg", ["simulate", "R U", "--backend", "pybullet", "--video", "v.mp4"], "rubikbot[video]"),
    ("ompl", ["tables", "validate", "--force"], "rubikbot[robot]"),
])
def test_missing_extras_name_the_extra(tmp_path, module, args, extra):
    (tmp_path / "s.yaml").write_text("cubes: [{random: 1}]\n")
    args = [str(tmp_path / "s.yaml") if a == "S" else a for a in args]
    code = (f"import sys; sys.modules[{module!r}] = None; sys.argv = ['rubikbot', *{args!r}]; "
            "from rubikbot.cli import main; main()")
    env = {"RUBIKBOT_CACHE_DIR": str(tmp_path / "cache")}
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path,
                            timeout=120, env={**os.environ, **env})
    assert result.returncode == 2, result.stderr
    assert extra in result.stderr and result.stderr.count("\n") == 1, result.stderr
