#!/usr/bin/env python3
"""Deck fuzzer for the fluctus driver (issue 15).

Mutates the example decks (keys deleted, duplicated, renamed; wrong types;
extreme numbers, NaN and inf; long and unicode strings; truncated and binary
files; bad --set) and runs each with `fluctus check` and, when that accepts
it, a 2-step `fluctus run`, under a timeout and a memory limit. A case fails
on a signal, a timeout, an exit code other than 0/1/2, "internal error" or
"out of memory" in the output. Seeded: the same seed gives the same cases;
a failing case prints its deck and command line.

usage: fuzz_decks.py FLUCTUS SOURCE_DIR WORK_DIR [--seed N] [--seconds S] [--cases M]
"""
import argparse
import os
import random
import resource
import shutil
import subprocess
import sys
import time

MEMORY_LIMIT = 6 << 30  # bytes of address space per run
CHECK_TIMEOUT = 20      # seconds
RUN_TIMEOUT = 40

EXTREMES = ["0", "-1", "1e308", "-1e308", "1e-308", "5e-324", "nan", "inf", "-inf", "1e400",
            "9223372036854775807", "-9223372036854775808", "99999999999999999999", "2147483648",
            "4294967296", "1e12", "1e13", "0.0", "-0.0", "1e-12"]
WRONG_TYPES = ['"text"', "true", "[1, 2]", "[1.0, 2.0, 3.0]", "[[1]]", "{a = 1}", "1979-05-27", '""',
               "[]", "[true, false, true]"]
STRINGS = ['"' + "a" * 5000 + '"', '"' + "n" * 230 + '"', '"\u00fc\u2603\U0001F600"', '"x\\u0000y"', '"../../x"', '"a/b"',
           '"\\n"', '" "', '"' + "\u00e9" * 300 + '"']


def limit_memory():
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))


def key_lines(lines):
    return [i for i, l in enumerate(lines) if "=" in l and not l.lstrip().startswith(("#", "["))]


def mutate(text, rng):
    """One to three mutations of a deck's text; returns (text, extra --set args)."""
    lines = text.split("\n")
    sets = []
    for _ in range(rng.choice([1, 1, 1, 2, 3])):
        kl = key_lines(lines)
        kind = rng.choice(["delete", "duplicate", "rename", "type", "extreme", "extreme", "string",
                           "truncate", "binary", "set", "section"])
        if kind in ("delete", "duplicate", "rename", "type", "extreme", "string") and not kl:
            kind = "set"
        if kind == "delete":
            del lines[rng.choice(kl)]
        elif kind == "duplicate":
            i = rng.choice(kl)
            lines.insert(i + 1, lines[i])
        elif kind == "rename":
            i = rng.choice(kl)
            k, v = lines[i].split("=", 1)
            lines[i] = k.rstrip() + rng.choice(["x", "_", "s", "\u00e9"]) + " =" + v
        elif kind in ("type", "extreme", "string"):
            i = rng.choice(kl)
            k, v = lines[i].split("=", 1)
            pool = {"type": WRONG_TYPES, "extreme": EXTREMES, "string": STRINGS}[kind]
            new = rng.choice(pool)
            if kind == "extreme" and v.strip().startswith("["):
                new = "[" + ", ".join(rng.choice(EXTREMES) for _ in range(3)) + "]"
            lines[i] = k + "= " + new
        elif kind == "truncate":
            t = "\n".join(lines)
            lines = t[: rng.randint(0, max(0, len(t) - 1))].split("\n")
        elif kind == "binary":
            t = bytearray("\n".join(lines), "utf-8", "surrogateescape")
            for _ in range(rng.randint(1, 8)):
                t.insert(rng.randint(0, len(t)), rng.randint(0, 255))
            lines = t.decode("utf-8", "surrogateescape").split("\n")
        elif kind == "section":
            lines.insert(rng.randint(0, len(lines)), rng.choice(["[particles]", "[continuum]", "[noise_probe]",
                                                                  "[structure_factor]", "[bogus]", "[run]"]))
        else:
            key = rng.choice(["run.steps", "run.dt", "grid.cells", "grid.length", "grid.ranks", "output.every",
                              "particles.diameter", "continuum.density", "run.name", "structure_factor.max_lag",
                              "nope.key", "run", "=", ""])
            val = rng.choice(EXTREMES + WRONG_TYPES + STRINGS + ["[4, 4, 4]", "[1, 1, 1]", "[0, 0, 0]"])
            sets.append(rng.choice([f"{key}={val}", f"{key}", f"{key}=", f"={val}"]))
    return "\n".join(lines), sets


def run(cmd, cwd, timeout):
    try:
        p = subprocess.run(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=timeout,
                           preexec_fn=limit_memory)
        return p.returncode, (p.stdout + p.stderr).decode("utf-8", "replace")
    except subprocess.TimeoutExpired as e:
        out = (e.stdout or b"") + (e.stderr or b"")
        return "timeout", out.decode("utf-8", "replace")


def verdict(rc, out):
    if rc == "timeout":
        return "timed out"
    if rc < 0:
        return f"killed by signal {-rc}"
    if rc not in (0, 1, 2):
        return f"exit code {rc}"
    for bad in ("internal error", "out of memory"):
        if bad in out:
            return f"'{bad}' in the output"
    return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("fluctus")
    ap.add_argument("source")
    ap.add_argument("work")
    ap.add_argument("--seed", type=int, default=15)
    ap.add_argument("--seconds", type=float, default=60)
    ap.add_argument("--cases", type=int, default=100000)
    a = ap.parse_args()
    rng = random.Random(a.seed)
    examples = sorted(os.path.join(a.source, "examples", f) for f in os.listdir(os.path.join(a.source, "examples"))
                      if f.endswith(".toml"))
    texts = {e: open(e, encoding="utf-8").read() for e in examples}
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    env_dir = os.path.join(a.work, "case")
    start = time.monotonic()
    cases = failures = runs = 0
    while cases < a.cases and time.monotonic() - start < a.seconds:
        cases += 1
        example = rng.choice(examples)
        text, sets = mutate(texts[example], rng)
        shutil.rmtree(env_dir, ignore_errors=True)
        os.makedirs(env_dir)
        deck = os.path.join(env_dir, "deck.toml")
        with open(deck, "w", encoding="utf-8", errors="surrogateescape") as f:
            f.write(text)
        set_args = [x for s in sets for x in ("--set", s)]
        # Small and short: the examples' own sizes, 2 steps, outputs in the case folder.
        small = ["--set", 'output.dir="out"', "--set", "run.steps=2", "--set", "log.level=\"quiet\""]
        steps = [("check", [a.fluctus, "check", "deck.toml"] + set_args, CHECK_TIMEOUT),
                 ("run", [a.fluctus, "run", "deck.toml"] + set_args + small, RUN_TIMEOUT)]
        for name, cmd, timeout in steps:
            rc, out = run(cmd, env_dir, timeout)
            if name == "run":
                runs += 1
            why = verdict(rc, out)
            if why:
                failures += 1
                print(f"FAIL (seed {a.seed}, case {cases}, from {os.path.basename(example)}): {name} {why}")
                print("  command:", " ".join(repr(c) for c in cmd[1:]))
                print("  output:", out[-1500:].replace("\n", "\n    "))
                print("  deck:\n    " + text[:3000].replace("\n", "\n    "))
                break
            if name == "check" and rc != 0:
                break  # a refused deck is not run
    print(f"fuzz: seed {a.seed}: {cases} decks, {runs} runs, {time.monotonic() - start:.0f} s")
    print(f"{cases - failures} passed, {failures} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
