"""Spoken corrections: word error rate of the offline transcriber, and what it costs the critic.

    .venv/bin/python benchmarks/reader/speech_wer.py [--data runs/critic_bench/can/interactions_long.hdf5 \
        runs/critic_bench/can/interactions_short.hdf5] [--n 40] [--voices en-us en-gb] [--critic embedded]

Takes the first ``n`` stops of simulated-user interaction datasets (their corrections and
privileged intents; `benchmarks/reader/critic_accuracy.py` makes them), speaks each correction with
espeak-ng in each voice, transcribes it with Whisper tiny.en with and without the task's domain
prompt, and reports the word error rate (case and punctuation ignored) and the critic's accuracy
against the oracle on the typed text and on each transcript, side by side.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from olaf.critic import make_critic
from olaf.critic.accuracy import load_queries
from olaf.critic.grounded import oracle_decision
from olaf.envs import TASKS
from olaf.users import speech


def words(text: str) -> list[str]:
    return re.sub(r"[^a-z0-9' ]+", " ", text.lower().replace("-", " ")).split()


def edit_distance(a: list[str], b: list[str]) -> int:
    row = list(range(len(b) + 1))
    for i, x in enumerate(a, 1):
        prev, row[0] = row[0], i
        for j, y in enumerate(b, 1):
            prev, row[j] = row[j], min(row[j] + 1, row[j - 1] + 1, prev + (x != y))
    return row[-1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--data", nargs="+", default=["runs/critic_bench/can/interactions_long.hdf5",
                                                       "runs/critic_bench/can/interactions_short.hdf5"])
    parser.add_argument("--n", type=int, default=40, help="stops in all (half from each dataset)")
    parser.add_argument("--voices", nargs="+", default=["en-us", "en-gb"])
    parser.add_argument("--critic", default="embedded")
    args = parser.parse_args()
    ok, why = speech.available()
    if not ok:
        raise SystemExit(why)
    queries = load_queries(args.data, limit=max(1, args.n // len(args.data)))[: args.n]
    task = queries[0][0].task
    cls = TASKS.load(task)
    prompt = speech.domain_prompt([cls.object_noun, *cls.landmark_aliases,
                                   *(obj for obj, _ in cls.stage_goals.values())])
    critic = make_critic(args.critic, cache_dir=None)
    transcriber = speech.Transcriber()
    truth = [oracle_decision(q) for q, _ in queries]

    def right(query, text, reference) -> bool:
        decision = critic.decide(replace(query, correction=text))
        return decision.ok and decision.index == reference.index and decision.grip == reference.grip

    typed = [right(q, q.correction, t) for (q, _), t in zip(queries, truth)]
    rows, examples = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for voice in args.voices:
            for use_prompt in (False, True):
                errors = total = 0
                correct, seconds, audio = [], 0.0, 0.0
                for i, ((query, _), reference) in enumerate(zip(queries, truth)):
                    wav = Path(tmp) / f"{voice}_{i}.wav"
                    subprocess.run(["espeak-ng", "-v", voice, "-w", str(wav), query.correction], check=True,
                                   capture_output=True)
                    start = time.perf_counter()
                    heard = transcriber.transcribe(wav.read_bytes(), prompt if use_prompt else None)
                    seconds += time.perf_counter() - start
                    audio += heard.audio_seconds
                    errors += edit_distance(words(query.correction), words(heard.text))
                    total += len(words(query.correction))
                    correct.append(right(query, heard.text, reference))
                    if words(heard.text) != words(query.correction) and len(examples) < 12:
                        examples.append((voice, use_prompt, query.correction, heard.text))
                rows.append((voice, use_prompt, errors / total, float(np.mean(correct)), seconds / len(queries),
                             audio / len(queries)))
    print(f"\n{len(queries)} corrections ({task}; from {', '.join(args.data)}), critic {args.critic}; "
          f"typed text: critic right at {np.mean(typed):.0%} of stops\n")
    print("| voice | domain prompt | word error rate | critic right (typed: "
          f"{np.mean(typed):.0%}) | s to transcribe | s of speech |")
    print("|---|---|---|---|---|---|")
    for voice, use_prompt, wer, acc, sec, aud in rows:
        print(f"| {voice} | {'yes' if use_prompt else 'no'} | {wer:.1%} | {acc:.0%} | {sec:.2f} | {aud:.1f} |")
    print(f"\ndomain prompt: {prompt!r}\n\nsome misheard corrections (voice, prompt, said, heard):")
    for voice, use_prompt, said, heard in examples:
        print(f"- {voice}, {'prompt' if use_prompt else 'no prompt'}: {said!r} -> {heard!r}")


if __name__ == "__main__":
    main()
