"""``meshstaple run CONFIG [--set KEY=VALUE] [--json FILE]``: the models a config asks for, as a table."""

from __future__ import annotations

import json
import math

from meshstaple._kernels.compiling import compile_seconds
from meshstaple.cli.common import output_file, progress_bar, with_config

__all__ = ["register", "format_table"]


def format_table(name: str, result, compiling_s: float = 0.0) -> str:
    """A readable table of a :class:`~meshstaple.model.pipeline.RunResult`.

    ``compiling_s``: the part of the run's wall time spent compiling kernels
    (a first run's), said on a line of its own when there was any.
    """
    lines = [
        f"meshstaple {result.version}  {name}  backend={result.backend}  seed={result.seed}",
        f"{'output':<8} {'value':>14} {'stderr':>11} {'rse':>9}",
    ]
    for key, est in result.results.items():
        if math.isnan(est.value):
            lines.append(f"{key:<8} {'undefined':>14}")
            continue
        stderr = f"{est.stderr:.2g}" if math.isfinite(est.stderr) else "undefined"  # a note says why
        rse = f"{100 * est.rse:.3f}%" if math.isfinite(est.rse) else "-"
        lines.append(f"{key:<8} {est.value:>14.6g} {stderr:>11} {rse:>9}")
    lines.append(f"samples {result.samples}  wall {result.wall_s:.2f} s")
    if compiling_s > 0:
        lines.append(f"  of which compiling kernels {compiling_s:.2f} s (first run only; the rates below include it)")
    for stage, st in result.stages.items():
        lines.append(f"  {stage}: {st.samples} samples in {st.wall_s:.2f} s ({st.rate:.3g}/s), stopped on {st.stop}")
    if "rejection_rate" in result.extra:
        lines.append(f"  placement rejection rate {result.extra['rejection_rate']:.4f}")
    for note in result.notes:
        lines.append(f"note: {note}")
    return "\n".join(lines)


def run(args) -> int:
    from meshstaple.config import load_config
    from meshstaple.model.pipeline import run_config

    data = output_file(args.json, "--json")
    cfg = load_config(args.config, args.set)
    progress = progress_bar(cfg.name)
    compiled = compile_seconds()
    try:
        result = run_config(cfg, progress=progress)
    finally:
        progress.close()
    print(format_table(cfg.name, result, compile_seconds() - compiled))
    if data:
        data.write_text(json.dumps(result.to_dict(), indent=2))
    return 0


def register(sub) -> None:
    """Add ``run`` to the CLI's subparsers."""
    p = with_config(sub.add_parser("run", help="run the models a config asks for"))
    p.add_argument("--json", help="write the results as JSON to this file")
    p.set_defaults(func=run)
