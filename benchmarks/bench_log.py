"""MCAP log write per message: the per-message writer this project had (one
``mcap.writer.Writer.add_message`` call and one Python-formatted JSON string per message)
against twin.io.log.write_log (orjson column formatting + bulk records,
twin/io/mcap_bulk.py), side by side in one run; prints the ratio, no verdict.

    python benchmarks/bench_log.py [--repeats 5] [--scenario scenarios/sta3_tracking.yaml]

Both write the same recording (the scenario's run) to a real file; each figure is the
best of ``--repeats`` interleaved rounds (the machine is shared). The two files are read
back with the mcap reader and must hold the same messages (checked before timing).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap.writer import Writer

from twin.config.scenario import load_scenario
from twin.io.log import OPTIONAL_TOPICS, _schema, topic_columns, write_log
from twin.sim.backends import make_simulation

ROOT = Path(__file__).resolve().parent.parent


def write_log_per_message(path: Path, recording, *, every: int, scenario_yaml: str) -> None:
    """The writer as it was before the bulk writer (reference for the ratio)."""
    mapping = {topic: fields for topic, fields in topic_columns(recording.columns).items()
               if fields or topic not in OPTIONAL_TOPICS}
    rows = recording.data[::every]
    t = rows[:, recording.columns.index("t")]
    log_ns = np.round(t * 1e9).astype(np.int64).tolist()

    def num(v: float) -> str:
        return repr(v) if v == v and v not in (float("inf"), float("-inf")) else "null"

    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="", library="aero2-twin")
        writer.add_metadata("scenario", {"yaml": scenario_yaml})
        writer.add_metadata("aero2.columns", {"json": json.dumps(mapping)})
        writer.add_metadata("aero2.run", {"status": "ok", "error": ""})
        writer.add_attachment(create_time=0, log_time=0, name="scenario.yaml",
                              media_type="application/yaml", data=scenario_yaml.encode())
        t_list = t.tolist()
        for topic, fields in mapping.items():
            names = list(fields)
            schema_id = writer.register_schema(name=topic.strip("/").replace("/", "."),
                                               encoding="jsonschema", data=_schema(topic, names))
            channel_id = writer.register_channel(topic=topic, message_encoding="json", schema_id=schema_id)
            cols = [recording.columns.index(fields[n]) for n in names]
            values = rows[:, cols].tolist()
            keys = ['"t":'] + [f'"{n}":' for n in names]
            for seq, (ns, tt, vals) in enumerate(zip(log_ns, t_list, values)):
                body = ",".join(k + num(v) for k, v in zip(keys, (tt, *vals)))
                writer.add_message(channel_id=channel_id, log_time=ns, publish_time=ns,
                                   sequence=seq, data=("{" + body + "}").encode())
        writer.finish()


def messages(path: Path) -> list[tuple[str, int, dict]]:
    with open(path, "rb") as f:
        out = [(c.topic, m.log_time, json.loads(m.data)) for _s, c, m in make_reader(f).iter_messages()]
    return sorted(out, key=lambda x: (x[0], x[1]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "sta3_tracking.yaml"))
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    rec = make_simulation(sc).run().recording
    every, text = sc.ticks_per_log, "name: bench\n"
    with tempfile.TemporaryDirectory() as tmp:
        old, new = Path(tmp) / "old.mcap", Path(tmp) / "new.mcap"
        write_log_per_message(old, rec, every=every, scenario_yaml=text)
        write_log(new, rec, every=every, scenario_yaml=text)
        ref, got = messages(old), messages(new)
        assert ref == got, "the two writers disagree"
        n = len(ref)
        best = {"per-message (before)": float("inf"), "bulk (twin.io.log)": float("inf")}
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            write_log_per_message(old, rec, every=every, scenario_yaml=text)
            best["per-message (before)"] = min(best["per-message (before)"], time.perf_counter() - t0)
            t0 = time.perf_counter()
            write_log(new, rec, every=every, scenario_yaml=text)
            best["bulk (twin.io.log)"] = min(best["bulk (twin.io.log)"], time.perf_counter() - t0)
        print(f"{Path(args.scenario).name}: {rec.n} ticks, {n} messages (same messages in both files), "
              f"sizes {old.stat().st_size / 1e6:.2f} / {new.stat().st_size / 1e6:.2f} MB")
    for name, s in best.items():
        print(f"  {name:<22} {s:.4f} s  {s / n * 1e6:6.2f} us/message")
    print(f"  ratio per message: {best['per-message (before)'] / best['bulk (twin.io.log)']:.1f}x faster")


if __name__ == "__main__":
    main()
