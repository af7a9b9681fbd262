"""Layering of sb3_colregs.training: torch-free import, and no import of the CLI modules that sit above it."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import sb3_colregs.training

CLI_MODULES = {f"sb3_colregs.{m}" for m in ("train", "tune", "zoo", "evaluate", "rollout", "plot_training")}


def test_import_does_not_import_torch_or_sb3() -> None:
    code = ("import sys, sb3_colregs.training; "
            "assert not {'torch', 'stable_baselines3', 'optuna'} & set(sys.modules), sorted(sys.modules)")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_no_module_imports_a_cli_module() -> None:
    folder = Path(sb3_colregs.training.__file__).parent
    for path in sorted(folder.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names = {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                names = {base} | {f"{base}.{a.name}" for a in node.names}
            else:
                continue
            assert not names & CLI_MODULES, f"{path.name} imports {sorted(names & CLI_MODULES)}"
