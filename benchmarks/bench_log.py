"""The log's cost, measured side by side in one process; prints figures and ratios, no verdict.

    python benchmarks/bench_log.py [--repeats 5] [--scenario scenarios/sta3_tracking.yaml]

1. **A logged run against the same run without a log**: ``run_scenario(sc, DIR)`` (log
   written as the run goes, metrics, scenario.yaml, folder swap) against ``run_scenario(sc)``
   (the simulation and its metrics only), best of ``--repeats`` interleaved rounds.
2. **Writers, per message**, on the same recording (the scenario's run) and the same JSON
   messages (signals, ``foxglove.FrameTransforms``, ``foxglove.SceneUpdate``):
   * the project's bulk writer (twin/io/log_stream.py: numpy records, one chunk per block);
   * ``mcap.writer.Writer.add_message``, one call per message;
   * foxglove-sdk: ``foxglove.open_mcap`` with one ``Channel.log`` call per message (the SDK
     writes the MCAP in its Rust core);
   * foxglove-sdk typed: ``foxglove.messages.FrameTransforms`` objects built and logged per
     tick (the SDK's protobuf path), for the transforms only.
   The files are read back with the mcap reader and must hold the same messages (checked
   before timing).
3. **Compression** of the same one-second chunks (every message of a simulated second):
   zstd level 1 (its default tables) against the writer's ``fast`` strategy with
   chunk-sized tables (twin/io/mcap_bulk.py ``ZSTD_PARAMS``), and lz4; time and size.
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
from twin.io.log_stream import TF_TOPIC, LogEncoder, LogWriter
from twin.io.mcap_bulk import zstd_compressor
from twin.pipeline.run import run_scenario
from twin.sim.backends import make_simulation

ROOT = Path(__file__).resolve().parent.parent


def encoded(rec, sc, model) -> tuple[LogEncoder, list]:
    enc = LogEncoder(rec.columns, every=sc.ticks_per_log, period=sc.control_period, model=model,
                     log_rate_hz=sc.log.rate)
    return enc, enc.encode(rec.data)


def write_bulk(path: Path, rec, sc, model) -> None:
    with open(path, "wb") as f:
        w = LogWriter(f, rec.columns, every=sc.ticks_per_log, period=sc.control_period, scenario_yaml="name: b\n",
                      model=model, log_rate_hz=sc.log.rate)
        block = 100 * sc.ticks_per_log  # one simulated second per block, as a run streams it
        for a in range(0, rec.n, block):
            w.write(rec.data[a:a + block])
        w.finish()


def write_mcap_per_message(path: Path, specs, blocks) -> None:
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start(profile="", library="bench")
        ids = {}
        for s in specs:
            schema = writer.register_schema(name=s.schema_name, encoding=s.schema_encoding, data=s.schema)
            ids[s.topic] = writer.register_channel(topic=s.topic, message_encoding=s.message_encoding, schema_id=schema)
        for topic, ns, msgs in blocks:
            cid = ids[topic]
            for seq, (t, m) in enumerate(zip(ns.tolist(), msgs)):
                writer.add_message(channel_id=cid, log_time=t, publish_time=t, sequence=seq, data=m)
        writer.finish()


def write_sdk_per_message(path: Path, specs, blocks) -> None:
    import foxglove

    ctx = foxglove.Context()
    with foxglove.open_mcap(path, allow_overwrite=True, context=ctx):
        channels = {s.topic: foxglove.Channel(s.topic, schema=foxglove.Schema(name=s.schema_name,
                                                                               encoding=s.schema_encoding,
                                                                               data=s.schema),
                                              message_encoding="json", context=ctx) for s in specs}
        for topic, ns, msgs in blocks:
            log = channels[topic].log
            for t, m in zip(ns.tolist(), msgs):
                log(m, log_time=t)


def write_sdk_typed_transforms(path: Path, blocks) -> int:
    """The transforms through the SDK's typed messages (protobuf); returns the message count."""
    import foxglove
    from foxglove.messages import FrameTransform, FrameTransforms, Quaternion, Timestamp, Vector3

    ctx = foxglove.Context()
    parsed = [(t, json.loads(m)) for topic, ns, msgs in blocks if topic == TF_TOPIC for t, m in zip(ns.tolist(), msgs)]
    t0 = time.perf_counter()
    with foxglove.open_mcap(path, allow_overwrite=True, context=ctx):
        from foxglove.channels import FrameTransformsChannel

        channel = FrameTransformsChannel("/tf", context=ctx)
        for t, msg in parsed:
            channel.log(FrameTransforms(transforms=[FrameTransform(
                timestamp=Timestamp(sec=x["timestamp"]["sec"], nsec=x["timestamp"]["nsec"]),
                parent_frame_id=x["parent_frame_id"], child_frame_id=x["child_frame_id"],
                translation=Vector3(**x["translation"]), rotation=Quaternion(**x["rotation"]))
                for x in msg["transforms"]]), log_time=t)
    return len(parsed), time.perf_counter() - t0


def messages(path: Path) -> list[tuple[str, int, bytes]]:
    with open(path, "rb") as f:
        return sorted((c.topic, m.log_time, m.data) for _s, c, m in make_reader(f).iter_messages())


def best_of(repeats: int, fns: dict) -> dict:
    best = {name: float("inf") for name in fns}
    for _ in range(repeats):
        for name, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "sta3_tracking.yaml"))
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    sim = make_simulation(sc)
    rec, model = sim.run().recording, sim.model
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        runs = best_of(args.repeats, {"without a log": lambda: run_scenario(sc),
                                      "logged": lambda: run_scenario(sc, tmp / "run")})
        print(f"{Path(args.scenario).name}: {sc.duration:g} s simulated, {rec.n} ticks, log at {sc.log.rate:g} Hz")
        for name, s in runs.items():
            print(f"  run {name:<14} {s:.3f} s")
        print(f"  logged / without: {runs['logged'] / runs['without a log']:.2f}x")

        enc, blocks = encoded(rec, sc, model)
        n = sum(len(m) for _t, _ns, m in blocks)
        paths = {k: tmp / f"{k}.mcap" for k in ("bulk", "mcap", "sdk")}
        write_bulk(paths["bulk"], rec, sc, model)
        write_mcap_per_message(paths["mcap"], enc.specs, blocks)
        write_sdk_per_message(paths["sdk"], enc.specs, blocks)
        ref = messages(paths["bulk"])
        assert messages(paths["mcap"]) == ref and messages(paths["sdk"]) == ref, "the writers disagree"
        def encode_only() -> None:
            e = LogEncoder(rec.columns, every=sc.ticks_per_log, period=sc.control_period, model=model,
                           log_rate_hz=sc.log.rate)
            block = 100 * sc.ticks_per_log
            for a in range(0, rec.n, block):
                e.encode(rec.data[a:a + block])

        writers = best_of(args.repeats, {
            "JSON encoding only": encode_only,
            "bulk (twin)": lambda: write_bulk(paths["bulk"], rec, sc, model),
            "mcap add_message": lambda: write_mcap_per_message(paths["mcap"], enc.specs, blocks),
            "foxglove-sdk log": lambda: write_sdk_per_message(paths["sdk"], enc.specs, blocks)})
        print(f"  writers, {n} messages (same messages in every file; the bulk writer's time includes the "
              f"JSON encoding, the per-message writers' times do not):")
        for name, s in writers.items():
            print(f"    {name:<18} {s:.4f} s  {s / n * 1e6:6.2f} us/message  "
                  f"{s / writers['bulk (twin)']:.1f}x the bulk writer")
        n_tf, s_tf = write_sdk_typed_transforms(tmp / "typed.mcap", blocks)
        print(f"    foxglove-sdk typed FrameTransforms: {s_tf / n_tf * 1e6:.2f} us/message ({n_tf} messages)")
        compression(rec, sc, model, args.repeats)


def compression(rec, sc, model, repeats: int) -> None:
    import lz4.frame
    import zstandard

    enc = LogEncoder(rec.columns, every=sc.ticks_per_log, period=sc.control_period, model=model,
                     log_rate_hz=sc.log.rate)
    second = 100 * sc.ticks_per_log
    chunks = [b"".join(m for _topic, _ns, msgs in enc.encode(rec.data[a:a + second]) for m in msgs)
              for a in range(0, rec.n, second)]
    raw = sum(map(len, chunks))
    coders = {"zstd level 1": zstandard.ZstdCompressor(level=1).compress, "zstd fast (twin)": zstd_compressor().compress,
              "lz4": lz4.frame.compress}
    times = best_of(repeats, {name: (lambda f=f: [f(c) for c in chunks]) for name, f in coders.items()})
    print(f"  compression of {len(chunks)} one-second chunks, {raw / 1e6:.1f} MB of messages:")
    for name, f in coders.items():
        size = sum(len(f(c)) for c in chunks)
        print(f"    {name:<17} {times[name]:.4f} s  {size / 1e6:5.2f} MB  ({times[name] / times['zstd level 1']:.2f}x the "
              f"time of level 1)")


if __name__ == "__main__":
    main()
