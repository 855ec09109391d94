"""Section 6 of the README: the ``roadest`` command's timings."""

from __future__ import annotations


def cli_lines(cli: dict | None) -> list[str]:
    """The command timings (:func:`~roadest_bench.cli_timings.bench_cli`), or a line saying
    they were not measured."""
    lines = ["## 6. The `roadest` command", ""]
    if cli is None:
        return lines + ["Not measured in this run (`--skip-cli`).", ""]
    rows = list(cli["commands"])
    if cli.get("calibrate"):
        rows.append(cli["calibrate"])
    lines += [
        f"Fresh processes (`python -m roadest.cli`, as the `roadest` script runs), on drives of"
        f" {cli['drive_m']:g} m at {cli['speed_kmh']:g} km/h over class C roads (`roadest"
        " simulate`) and a measured class C profile of the same length; median of"
        f" {rows[0]['repeats'] if rows else 0} runs, the start-up of the interpreter and its"
        " imports included:",
        "",
        "| command | wall (s) | CPU (s) |",
        "| --- | --- | --- |",
        *[f"| `{r['command']}` | {r['wall_s']:.2f} | {r['cpu_s']:.2f} |" for r in rows],
        "",
    ]
    if not cli.get("calibrate"):
        lines += [
            "`roadest calibrate` (on two drives): not timed, this `roadest` has no such command.",
            "",
        ]
    return lines
