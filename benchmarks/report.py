"""Shared by the benchmark scripts: markdown tables and the sections they own in BENCHMARKS.md."""

from __future__ import annotations

import os
import platform
import re
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def table(header: list[str], rows: list[list[str]]) -> list[str]:
    """Markdown table lines: the first column left-aligned, the others right-aligned (numbers)."""
    rule = ["---"] + ["---:"] * (len(header) - 1)
    return [f"| {' | '.join(line)} |" for line in (header, rule, *rows)]


def footer(command: str, *versions: str) -> list[str]:
    """The closing line of a report: the command that made it, the machine, the versions, the date."""
    details = ", ".join(
        (f"{os.cpu_count()} CPUs", *versions, f"Python {platform.python_version()}", time.strftime("%Y-%m-%d"))
    )
    return ["", f"Command: `{command}`; {details}."]


def write_section(text: str, name: str) -> None:
    """Replace the text between ``<!-- name:begin -->`` and ``<!-- name:end -->`` in BENCHMARKS.md,
    appending the section if it is not there yet; the file is replaced atomically."""
    path = ROOT / "BENCHMARKS.md"
    current = path.read_text() if path.exists() else "# Benchmarks\n"
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    block = f"{begin}\n{text}\n{end}"
    if begin in current:
        updated = re.sub(re.escape(begin) + ".*?" + re.escape(end), lambda _: block, current, flags=re.S)
    else:
        updated = current.rstrip() + "\n\n" + block + "\n"
    fd, tmp = tempfile.mkstemp(dir=ROOT, prefix=".BENCHMARKS.", suffix=".md")
    with os.fdopen(fd, "w") as f:
        f.write(updated)
    os.replace(tmp, path)


def publish(lines: list[str], name: str, quick: bool) -> None:
    """Print the report; unless ``quick``, also write it into its BENCHMARKS.md section."""
    text = "\n".join(lines)
    print(text)
    if not quick:
        write_section(text, name)
        print(f"updated {ROOT / 'BENCHMARKS.md'} ({name})", file=sys.stderr)
