#!/usr/bin/env python3
"""Where the time of `softarm inverse` goes: instructions per pose by stage (callgrind), and the
wall time, CPU time and peak memory of a large run (`/usr/bin/time`).

    python3 benches/cli/profile.py ROBOT [--poses 20000] [--large POSES.csv]
        [--softarm target/release/softarm]

ROBOT is a built-in name or a TOML file. The script writes a pose file of `--poses` poses with
make_poses.py (next to this script), runs the batch under `valgrind --tool=callgrind` on it and
on an empty file (the start-up), and prints, per pose, the parse (`PoseReader::next_chunk`, the
reader thread), the compute (`Job::compute_into`, the library's `Arm::inverse_statics_in`
inside), the format (`render`) and the rest (writing, channels, threads), from each stage's
inclusive count. With `--large FILE` it also times the batch on FILE (e.g. the 10^6 poses of
make_poses.py) with `/usr/bin/time`, and runs it once more reading each thread's CPU time from
/proc (Linux) while it runs: the reader, the two rayon workers (compute and format) and the
writer (the calling thread); their sum over the cores bounds the wall time on an idle machine
from below. Needs a release build (`cargo build --release -p
softarm-cli`), valgrind and callgrind_annotate; only the Python standard library is used.
"""

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time

STAGES = [
    ("parse", r"PoseReader<R>::next_chunk \["),
    ("compute", r"Job>::compute(_into)? \["),
    ("  of it the library", r"Arm>::inverse_statics(_in)? \["),
    ("format", r"batch::render \["),
]


def callgrind_total(softarm, robot, poses, out_file):
    """The instruction total of one run, and the annotated profile."""
    with tempfile.TemporaryDirectory() as tmp:
        cg = os.path.join(tmp, "cg.out")
        run = subprocess.run(
            [
                "valgrind",
                "--tool=callgrind",
                f"--callgrind-out-file={cg}",
                softarm,
                "inverse",
                "--robot",
                robot,
                "--poses",
                poses,
                "--out",
                out_file,
            ],
            capture_output=True,
            text=True,
        )
        if run.returncode != 0:
            sys.exit(f"softarm inverse failed under callgrind:\n{run.stderr}")
        total = int(re.search(r"Collected : (\d+)", run.stderr).group(1))
        annotated = subprocess.run(
            ["callgrind_annotate", "--inclusive=yes", cg],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
    return total, annotated


def stage_count(annotated, pattern):
    """The largest inclusive count of a line matching `pattern` (the function's own entry)."""
    counts = [
        int(line.split()[0].replace(",", ""))
        for line in annotated.splitlines()
        if re.search(pattern, line) and "=>" not in line and line.strip()[0].isdigit()
    ]
    return max(counts, default=0)


def thread_cpu(command):
    """Wall time and the CPU seconds of each thread of `command` (polled from /proc every 20 ms;
    a thread's last reading before it ends)."""
    ticks = os.sysconf("SC_CLK_TCK")
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    cpu = {}
    start = time.time()
    while proc.poll() is None:
        try:
            tids = os.listdir(f"/proc/{proc.pid}/task")
        except OSError:
            break
        for tid in tids:
            try:
                with open(f"/proc/{proc.pid}/task/{tid}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            cpu[int(tid)] = (int(fields[11]) + int(fields[12])) / ticks
        time.sleep(0.02)
    return time.time() - start, cpu


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("robot")
    ap.add_argument("--poses", type=int, default=20000)
    ap.add_argument("--large")
    ap.add_argument("--softarm", default="target/release/softarm")
    args = ap.parse_args()
    here = os.path.dirname(os.path.abspath(__file__))
    with tempfile.TemporaryDirectory() as tmp:
        poses = os.path.join(tmp, "poses.csv")
        subprocess.run(
            [
                sys.executable,
                os.path.join(here, "make_poses.py"),
                args.robot,
                str(args.poses),
                poses,
                "--softarm",
                args.softarm,
            ],
            check=True,
        )
        empty = os.path.join(tmp, "empty.csv")
        with open(poses) as src, open(empty, "w") as dst:
            dst.write(src.readline())
        out = os.path.join(tmp, "out.csv")
        start, _ = callgrind_total(args.softarm, args.robot, empty, out)
        total, annotated = callgrind_total(args.softarm, args.robot, poses, out)
    per_pose = (total - start) / args.poses
    print(f"{args.robot}, {args.poses} poses: {per_pose / 1e3:.2f}k instructions per pose")
    known = 0.0
    for name, pattern in STAGES:
        n = stage_count(annotated, pattern) / args.poses
        if not name.startswith(" "):
            known += n
        print(f"  {name:20} {n / 1e3:6.2f}k ({100 * n / per_pose:4.1f} %)")
    rest = per_pose - known
    print(f"  {'rest':20} {rest / 1e3:6.2f}k ({100 * rest / per_pose:4.1f} %)")
    if args.large:
        with tempfile.TemporaryDirectory() as tmp:
            timed = subprocess.run(
                [
                    "/usr/bin/time",
                    "-f",
                    "%e s wall, %U+%S s CPU, %M KB",
                    args.softarm,
                    "inverse",
                    "--robot",
                    args.robot,
                    "--poses",
                    args.large,
                    "--out",
                    os.path.join(tmp, "out.csv"),
                ],
                capture_output=True,
                text=True,
            )
            if timed.returncode != 0:
                sys.exit(f"softarm inverse failed on {args.large}:\n{timed.stderr}")
            print(f"{args.large}: {timed.stderr.strip().splitlines()[-1]}")
            # Replacing the first run's output would free its pages in the writer's time.
            os.remove(os.path.join(tmp, "out.csv"))
            wall, cpu = thread_cpu(
                [
                    args.softarm,
                    "inverse",
                    "--robot",
                    args.robot,
                    "--poses",
                    args.large,
                    "--out",
                    os.path.join(tmp, "out.csv"),
                ]
            )
        # Thread ids in the order of creation: the calling thread (the writer), the reader,
        # the compute thread (waiting on rayon), then rayon's workers.
        print(f"  per thread (wall {wall:.2f} s):")
        for n, tid in enumerate(sorted(cpu)):
            role = ["writer (calling thread)", "reader", "compute (waits on rayon)"]
            name = role[n] if n < len(role) else "rayon worker"
            print(f"    {name:26} {cpu[tid]:5.2f} s")
        total = sum(cpu.values())
        cores = os.cpu_count() or 1
        print(f"    {'sum':26} {total:5.2f} s: at least {total / cores:.2f} s wall on {cores} idle cores")


if __name__ == "__main__":
    main()
