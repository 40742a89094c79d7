"""The written results: ``benchmarks.md`` (the tables) and ``benchmarks.json`` (everything)."""

from .._output import write_results

MIB = 2**20


def _fmt(value, unit):
    if value is None:
        return ""
    if unit == "us":
        return f"{value:.1f} us"
    if value >= 1:
        return f"{value:.2f} s"
    return f"{value * 1e3:.1f} ms"


def _header(result):
    env = result["environment"]
    return [
        f"# skgru benchmarks ({result['mode']})",
        "",
        f"- machine: {env['cpu']}, {env['logical_cpus']} logical CPUs, {env['platform']}",
        (
            f"- load average at start / end: {env['load_average_at_start']} / "
            f"{env.get('load_average_at_end')}"
        ),
        "- versions: " + ", ".join(f"{k} {v}" for k, v in env["versions"].items()),
        (
            f"- threads: torch intra-op {env['torch_threads']}, inter-op "
            f"{env['torch_interop_threads']}; environment {env['thread_env']}; skgru "
            "n_threads=1 unless a row says otherwise"
        ),
        (
            f"- medians of {result['sizes']['repeats']} interleaved runs, wall clock; "
            "the CPU ratio uses the process's CPU time instead"
        ),
        f"- total time {result['elapsed_s']:.0f} s",
    ]


def _rows(rows):
    lines = [
        "| section | measurement | value | baseline | baseline value | ratio | CPU ratio | note |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        cpu = f"{r['cpu_ratio']:.2f}" if r["cpu_ratio"] is not None else ""
        lines.append(
            f"| {r['section']} | {r['measurement']} | {_fmt(r['value'], r['unit'])} | "
            f"{r['baseline']} | {_fmt(r['baseline_value'], r['unit'])} | "
            f"{r['ratio']:.2f} | {cpu} | {r['note']} |"
        )
    return lines


def _targets(targets):
    lines = ["## Targets", "", "| target | value | limit | met |", "|---|---|---|---|"]
    for t in targets:
        sign = "<=" if t["better"] == "lower" else ">="
        lines.append(
            f"| {t['target']} | {t['value']:.3g} | {sign} {t['limit']:.3g} | "
            f"{'met' if t['met'] else 'missed'} |"
        )
    return lines


def _memory(runs, in_process):
    where = (
        "measured in the benchmark's own process (quick mode: not a measurement)"
        if in_process
        else "a fresh process per row"
    )
    lines = [
        f"## Peak memory ({where})",
        "",
        (
            "| call | sequences x frames | input MiB | output MiB | peak above start MiB "
            "| working MiB (peak - output) | whole-sequence states MiB |"
        ),
        "|---|---|---|---|---|---|---|",
    ]
    for m in runs:
        lines.append(
            f"| {m['method']} | {m['n_sequences']} x {m['length']} | "
            f"{m['input_bytes'] / MIB:.1f} | {m['output_bytes'] / MIB:.1f} | "
            f"{m['peak_above_start_bytes'] / MIB:.1f} | {m['working_bytes'] / MIB:.1f} | "
            f"{m['whole_sequence_states_bytes'] / MIB:.1f} |"
        )
    return lines


def markdown(result):
    """The table, with the machine, versions and thread settings above it."""
    workers = result["grid_search"]["torch threads in a fresh joblib worker"]
    footer = [
        f"- torch threads in a fresh joblib worker: {workers}; skgru sets n_threads "
        "(default 1) inside fit, predict and sample and restores it afterwards."
    ]
    blocks = [
        _header(result),
        _rows(result["rows"]),
        _targets(result["targets"]),
        _memory(result["memory"], result["sizes"]["memory_in_process"]),
        footer,
    ]
    return "\n\n".join("\n".join(block) for block in blocks) + "\n"


def write(result, out):
    """Write ``benchmarks.json`` and ``benchmarks.md`` into the folder ``out``; return the table."""
    table = markdown(result)
    write_results(out, "benchmarks", result, table)
    return table
