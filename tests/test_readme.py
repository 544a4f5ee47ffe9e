"""The README's Python snippet runs as written (at 2 epochs instead of 20)."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_snippet_runs(capsys):
    text = README.read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "the README has no Python snippet"
    code = blocks[0]
    assert "max_epochs=20" in code
    exec(compile(code.replace("max_epochs=20", "max_epochs=2"), "README.md", "exec"), {})
    printed = capsys.readouterr().out.splitlines()
    assert len(printed) == 3
    assert printed[0].startswith("{'tlppretrainer__lambda_cls'")
