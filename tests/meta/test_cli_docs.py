"""Every option of every command of the command line appears in the docs (README.md or
docs/*.md), spelled as ``--help`` spells it (both forms of a ``--x/--no-x`` flag)."""

from __future__ import annotations

import re
from pathlib import Path

import click
import typer

from loadersim.cli import app

ROOT = Path(__file__).resolve().parents[2]


def _options(command: click.Command, path: tuple[str, ...] = ()):
    if isinstance(command, click.Group):
        for name, sub in command.commands.items():
            yield from _options(sub, (*path, name))
    for param in command.params:
        if isinstance(param, click.Option):
            for opt in (*param.opts, *param.secondary_opts):
                if opt.startswith("--") and opt != "--help":
                    yield " ".join(path), opt


def test_every_option_is_in_the_docs():
    docs = "\n".join(p.read_text() for p in [ROOT / "README.md", *(ROOT / "docs").glob("*.md")])
    options = sorted(set(_options(typer.main.get_command(app))))
    assert len(options) > 150  # every command's, not none
    missing = [
        (cmd, opt) for cmd, opt in options if not re.search(rf"(?<![\w-]){opt}(?![\w-])", docs)
    ]
    assert missing == []
