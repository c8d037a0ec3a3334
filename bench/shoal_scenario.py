"""The scenario text the benchmarks run shoal on: a scenario file's text at another tolerance."""


def at_tolerance(base, rtol, method):
    """`base` (a scenario file's text) with `method`, `rtol`, `atol = rtol / 100` and
    `output_interval` = its duration: the run integrates from 0 to the end and writes the final
    state only (no samples, diagnostics or figures along the way). A `method` line in `base`
    is replaced."""
    duration = next(l.split("=")[1].strip() for l in base.splitlines() if l.startswith("duration"))
    text = [f'method = "{method}"']
    for line in base.splitlines():
        if line.startswith("rtol"):
            line = f"rtol = {rtol:e}"
        elif line.startswith("atol"):
            line = f"atol = {rtol / 100:e}"
        elif line.startswith("output_interval"):
            line = f"output_interval = {duration}"
        elif line.startswith("method"):
            continue
        text.append(line)
    return "\n".join(text) + "\n"
