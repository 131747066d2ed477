"""Runs the command blocks of README.md and of the docs/*.md walkthroughs as written.

usage: readme_commands.py ROOT SCRATCH [FILE.md ...]   (default: README.md and docs/*.md)

Each fenced block is run by bash in SCRATCH, where `build` links to ROOT/build, so that the
documented paths (build/release/..., out/...) resolve as they do from a checkout. A comment line
right before a block says how:

  <!-- run -->                      run it; it must exit 0
  <!-- run: background; ready when: COMMAND -->
                                    start it and go on once COMMAND succeeds (a server); it must
                                    still be running at the end, when it gets SIGTERM
  <!-- run: background until done; ready when: COMMAND -->
                                    the same, but at the end it must have exited 0 (an agent)
  <!-- not run: REASON -->          left out, with the reason printed

In README.md every block needs one of these, so that a new block cannot go untested by
accident; in docs/*.md only marked blocks run. Blocks run in file order; the files one by one,
each in a fresh SCRATCH subfolder. Exit 0 when every block passed.
"""
import glob
import os
import re
import subprocess
import sys
import time

MARK = re.compile(r"^<!--\s*(run|not run)\s*(?::\s*(.*?))?\s*-->\s*$")
TIMEOUT_S = 180


def blocks(path):
    """(line, marker, options, body) for each fenced block; marker None when unmarked."""
    lines = open(path, encoding="utf-8").read().split("\n")
    out, i = [], 0
    while i < len(lines):
        if lines[i].startswith("```"):
            start = i
            j = i + 1
            while j < len(lines) and not lines[j].startswith("```"):
                j += 1
            body = "\n".join(lines[start + 1:j])
            marker, options = None, ""
            k = start - 1
            while k >= 0 and not lines[k].strip():
                k -= 1
            m = MARK.match(lines[k].strip()) if k >= 0 else None
            if m:
                marker, options = m.group(1), m.group(2) or ""
            out.append((start + 1, marker, options, body))
            i = j + 1
        else:
            i += 1
    return out


def ready(command, cwd, env, process, deadline):
    while time.time() < deadline:
        if process.poll() is not None:
            return False
        if subprocess.run(["bash", "-c", command], cwd=cwd, env=env, stdout=subprocess.DEVNULL,
                          stderr=subprocess.DEVNULL).returncode == 0:
            return True
        time.sleep(0.2)
    return False


def run_file(path, root, scratch, required):
    name = os.path.relpath(path, root)
    os.makedirs(scratch, exist_ok=True)
    link = os.path.join(scratch, "build")
    if not os.path.exists(link):
        os.symlink(os.path.join(root, "build"), link)
    env = dict(os.environ)
    failures, ran, background = [], 0, []
    for line, marker, options, body in blocks(path):
        where = f"{name}:{line}"
        if marker is None:
            if required:
                failures.append(f"{where}: a command block without a <!-- run --> or "
                                "<!-- not run: REASON --> marker")
            continue
        if marker == "not run":
            print(f"readme: {where}: not run: {options}")
            continue
        ran += 1
        fields = [f.strip() for f in options.split(";") if f.strip()]
        kind = fields[0] if fields and not fields[0].startswith("ready when:") else ""
        ready_when = next((f[len("ready when:"):].strip() for f in fields
                           if f.startswith("ready when:")), "")
        log = os.path.join(scratch, f"block-{line}.log")
        if kind.startswith("background"):
            out = open(log, "w")
            p = subprocess.Popen(["bash", "-euo", "pipefail", "-c", body], cwd=scratch, env=env,
                                 stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
            background.append((where, kind, p, log))
            if ready_when and not ready(ready_when, scratch, env, p, time.time() + 60):
                failures.append(f"{where}: not ready ({ready_when}); output:\n"
                                + open(log).read()[-2000:])
                break
            print(f"readme: {where}: started ({kind})")
            continue
        try:
            r = subprocess.run(["bash", "-euo", "pipefail", "-c", body], cwd=scratch, env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               timeout=TIMEOUT_S)
            output, code = r.stdout, r.returncode
        except subprocess.TimeoutExpired as e:
            output, code = (e.stdout or b"").decode(errors="replace"), f"timeout {TIMEOUT_S} s"
        open(log, "w").write(output)
        if code != 0:
            failures.append(f"{where}: exit {code}; output:\n{output[-3000:]}")
            break
        print(f"readme: {where}: ok ({len(body.splitlines())} lines)")
    for where, kind, p, log in reversed(background):
        if kind == "background until done":
            try:
                code = p.wait(timeout=TIMEOUT_S)
            except subprocess.TimeoutExpired:
                code = f"still running after {TIMEOUT_S} s"
            if code != 0:
                failures.append(f"{where}: exit {code}; output:\n" + open(log).read()[-2000:])
        else:
            if p.poll() is not None:
                failures.append(f"{where}: exited {p.returncode} before the end; output:\n"
                                + open(log).read()[-2000:])
            else:
                os.killpg(p.pid, 15)
                p.wait(timeout=30)
    return ran, failures


def main():
    root, scratch = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    files = sys.argv[3:] or (["README.md"] + sorted(
        os.path.relpath(p, root) for p in glob.glob(os.path.join(root, "docs", "*.md"))))
    total, failures = 0, []
    for i, f in enumerate(files):
        ran, failed = run_file(os.path.join(root, f), root, os.path.join(scratch, str(i)),
                               required=(f == "README.md"))
        total += ran
        failures += failed
    for f in failures:
        print("FAIL: " + f, file=sys.stderr)
    print(f"readme: {total} blocks run, {len(failures)} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
