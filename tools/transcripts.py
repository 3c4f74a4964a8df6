#!/usr/bin/env python3
"""Command transcripts in the docs, produced by running the commands on the emulated robots.

    python tools/transcripts.py --check    # run every transcript, print a diff per stale block
    python tools/transcripts.py --write    # run them and rewrite the blocks in place
    python tools/transcripts.py --list     # the blocks, checked or skipped, without running

Markers (HTML comments, invisible on the rendered page):

    <!-- transcript: NAME [session=S] [exit=I:CODE,...] [answers=A,...]
                          [serve lines=N as-port=P] -->
    ```console
    $ uktool status
    ...output...
    ```

  The comment sits on the line right before a ```console block. Lines starting with `$ ` are
  commands; the lines after a command, up to the next command, are its output (stdout and stderr
  merged, in the order written). An output line `...` elides lines: the lines above it are the
  first lines of the output and the lines below it its last ones (`--write` keeps as many as the
  doc shows).

  session=S   blocks of one page with the same session share one scratch directory and one
              environment, and run in page order (default session: `main`). Sessions run in
              parallel; each starts in a fresh directory holding the repository's examples/.
  answers=A,B the answers to type when a command stops at a question (`... [Y/n]: `), in order;
              the transcript shows each after its question, as a terminal echoes it.
  exit=I:CODE the I-th command of the block (from 1) must exit with CODE; every other command
              must exit with 0.
  jitter      the block drives a simulator paced to the wall clock, where the moment a command
              reaches the device varies by a fraction of a control tick between runs: a
              decimal figure may differ from the doc's by one unit in its last printed digit
              (7.5 vs 7.4 mm/s). Whole numbers and everything else must still match exactly.
  serve       the block's last command is a server (`uktool emulate ...`): it is left running in
              the background until the session ends (then sent SIGINT, as Ctrl-C), and its first
              `lines=N` output lines are its transcript. Its first line is its port URL; with
              `as-port=P`, the TCP port it picked is written as P in the doc, and P in later
              commands of the session is replaced by the real port before they run.

    <!-- transcript: NAME skip reason="needs a real Uno" -->
    <!-- transcript-file: PATH [session=S] -->      before a fenced block: its text becomes the
                                                    file PATH in the session's directory
    <!-- transcript-setup: [session=S] [env="K=V ..."] [run="CMD"] [serve="CMD" export=VAR
                            as-port=P] [link="DIR ..."] -->
              setup not shown on the page, done when reached: environment variables, a shell
              command (output discarded, must succeed), a background server whose URL goes into
              VAR, and repository directories linked into the scratch directory (default:
              examples).

  `$ export NAME=VALUE` sets NAME for the rest of the session. Other commands run with bash in
  the session's directory, with the venv's bin/ first on PATH, no UKTOOL_* variables inherited,
  XDG_CACHE_HOME in the scratch directory and stdin closed.

Output as recorded (`--write`) and as compared (`--check`):

  - A line drawn over in place with carriage returns (the upload progress bar, only on a
    terminal otherwise) is a live display, not output: it is left out.
  - The repository's absolute path is written as /home/you/uktool.
  - Trailing blanks and trailing empty lines are dropped.

  Then `--check` compares doc and output with the fields in MASKS replaced by a placeholder on
  both sides: each is a wall-clock figure or an identifier that changes between runs without
  the behaviour changing. Everything else, every count, capacity, fault flag, CRC and measured
  figure, must match exactly. `--write` keeps the doc's line where it matches the output up to
  the masks, so the doc keeps the figures from the time it was written instead of churning.

The tool uses only the `uktool` command line and the files in examples/, never uktool's modules.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import difflib
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGES = ("README.md", "docs/*.md", "firmware/README.md")
# Pages that hold no transcripts of their own (kept out of the scan on purpose).
EXCLUDED = ("docs/architecture.md",)
SHOWN_ROOT = "/home/you/uktool"
COMMAND_TIMEOUT_S = 300.0
SERVE_TIMEOUT_S = 60.0

# (pattern, placeholder, why the field varies between runs). Applied to each output line of the
# doc and of the run before they are compared.
MASKS: tuple[tuple[re.Pattern[str], str, str], ...] = (
    (
        re.compile(r"\bin \d+\.\d+ s \(\d+ B/s\)"),
        "in <s> s (<n> B/s)",
        "upload: wall-clock transfer time and rate",
    ),
    (
        re.compile(r"(telemetry frames in )\d+(?:\.\d+)? s\b"),
        r"\1<s> s",
        "run: wall-clock duration of the run",
    ),
    (
        re.compile(r"\buptime \d+\.\d+ s\b"),
        "uptime <s> s",
        "status: wall-clock time since the device (emulator) started",
    ),
    (
        re.compile(r"((?:counts left| right) [+-])[1-9]\d+"),
        r"\1<n>",
        "check: counts over a pulse streamed on the wall clock (a tick of host latency moves them "
        "by a few counts; their signs, and 0 or 1, are kept)",
    ),
    (
        re.compile(r"\(build [0-9a-f]{8}\)"),
        "(build <id>)",
        "status: the firmware build id, a hash of the firmware sources",
    ),
)

# A question waiting for its answer: click's prompt with the default in brackets.
PROMPT = re.compile(r"\[[^\]\n]*\]: $")
MARK = re.compile(r"^<!--\s*transcript(-file|-setup)?:\s*(.*?)\s*-->\s*$")
FENCE = re.compile(r"^(`{3,})(\S*)\s*$")


def rel(path: Path) -> Path:
    return path.relative_to(ROOT) if path.is_relative_to(ROOT) else path


class TranscriptError(Exception):
    """A marker or block the tool cannot use (named by file and line)."""


@dataclass
class Command:
    text: str
    output: list[str]


@dataclass
class Block:
    path: Path
    line: int  # 1-based line of the marker
    name: str
    opts: dict[str, str]
    start: int  # index of the first line inside the fence
    end: int  # index of the closing fence
    commands: list[Command] = field(default_factory=list)

    @property
    def where(self) -> str:
        return f"{rel(self.path)}:{self.line} transcript {self.name}"

    @property
    def skipped(self) -> bool:
        return "skip" in self.opts

    @property
    def session(self) -> str:
        return self.opts.get("session", "main")


@dataclass
class Step:
    """One thing a session does, in page order: a transcript, a file, or hidden setup."""

    kind: str  # "block", "file", "setup"
    path: Path
    line: int
    opts: dict[str, str]
    block: Block | None = None
    text: str = ""


def parse_opts(text: str, where: str) -> tuple[str | None, dict[str, str]]:
    try:
        words = shlex.split(text)
    except ValueError as exc:
        raise TranscriptError(f"{where}: bad marker: {exc}") from None
    name = None
    opts: dict[str, str] = {}
    for i, w in enumerate(words):
        if "=" in w:
            k, v = w.split("=", 1)
            opts[k] = v
        elif i == 0:
            name = w
        else:
            opts[w] = ""
    return name, opts


def split_commands(lines: list[str], where: str) -> list[Command]:
    commands: list[Command] = []
    for ln in lines:
        if ln.startswith("$ "):
            commands.append(Command(ln[2:], []))
        elif not commands:
            raise TranscriptError(f"{where}: the block must start with a `$ ` command line")
        else:
            commands[-1].output.append(ln)
    return commands


def parse_page(path: Path) -> tuple[list[str], list[Step]]:
    """The page's lines and its steps. Unmarked console blocks with commands are an error."""
    lines = path.read_text(encoding="utf-8").split("\n")
    rel = globals()["rel"](path)
    steps: list[Step] = []
    pending: tuple[int, str, str] | None = None  # (line index, kind, option text)
    i = 0
    while i < len(lines):
        ln = lines[i]
        m = MARK.match(ln)
        if m:
            kind = {None: "block", "-file": "file", "-setup": "setup"}[m.group(1)]
            if kind == "setup":
                _, opts = parse_opts(m.group(2), f"{rel}:{i + 1}")
                steps.append(Step("setup", path, i + 1, opts))
            else:
                pending = (i, kind, m.group(2))
            i += 1
            continue
        f = FENCE.match(ln)
        if not f:
            if pending and ln.strip():
                raise TranscriptError(
                    f"{rel}:{pending[0] + 1}: a transcript marker must be "
                    "followed by its fenced block"
                )
            i += 1
            continue
        ticks, info = f.group(1), f.group(2)
        j = i + 1
        while j < len(lines) and not lines[j].startswith(ticks):
            j += 1
        if j == len(lines):
            raise TranscriptError(f"{rel}:{i + 1}: unclosed code fence")
        body = lines[i + 1 : j]
        has_commands = any(b.startswith("$ ") for b in body)
        if pending is None:
            if has_commands and info in ("", "console", "shell-session"):
                raise TranscriptError(
                    f"{rel}:{i + 1}: a command transcript without a "
                    "`<!-- transcript: NAME -->` marker (mark it, or mark it "
                    '`skip reason="..."`)'
                )
        else:
            mline, kind, text = pending
            where = f"{rel}:{mline + 1}"
            name, opts = parse_opts(text, where)
            if kind == "file":
                if not name:
                    raise TranscriptError(f"{where}: transcript-file needs a PATH")
                opts["path"] = name
                steps.append(Step("file", path, mline + 1, opts, text="\n".join(body) + "\n"))
            else:
                if not name:
                    raise TranscriptError(f"{where}: a transcript needs a NAME")
                if info != "console":
                    raise TranscriptError(f"{where}: a transcript is a ```console block")
                if "skip" in opts and not opts.get("reason"):
                    raise TranscriptError(f'{where}: `skip` needs reason="..."')
                block = Block(path, mline + 1, name, opts, i + 1, j)
                block.commands = split_commands(body, where)
                steps.append(Step("block", path, mline + 1, opts, block=block))
            pending = None
        i = j + 1
    if pending:
        raise TranscriptError(f"{rel}:{pending[0] + 1}: marker without a block")
    return lines, steps


def page_paths() -> list[Path]:
    found: list[Path] = []
    for pattern in PAGES:
        for p in sorted(ROOT.glob(pattern)):
            if str(p.relative_to(ROOT)) not in EXCLUDED:
                found.append(p)
    return found


# --- output normalisation ----------------------------------------------------------------------


def clean_output(raw: str, root: str = str(ROOT)) -> list[str]:
    """What a transcript records of a command's raw output (see the module docstring)."""
    out = []
    for ln in raw.split("\n"):
        if "\r" in ln:
            continue
        out.append(ln.replace(root, SHOWN_ROOT).rstrip())
    while out and not out[-1]:
        out.pop()
    return out


def mask(line: str) -> str:
    for pattern, placeholder, _ in MASKS:
        line = pattern.sub(placeholder, line)
    return line


def elide_shape(doc: list[str]) -> tuple[int, int] | None:
    """(head, tail) line counts around a `...` line, or None when the doc shows everything."""
    if "..." not in doc:
        return None
    k = doc.index("...")
    return k, len(doc) - k - 1


def shown(doc: list[str], actual: list[str], jitter: bool = False) -> list[str]:
    """The output as the doc should show it: the run's lines, elided as the doc elides them,
    with the doc's own line kept wherever it matches the run's up to the masks (and, with
    `jitter`, up to one unit in the last digit of its decimal figures)."""
    shape = elide_shape(doc)
    if shape is not None:
        head, tail = shape
        if len(actual) > head + tail:
            return [
                *keep_doc(doc[:head], actual[:head], jitter),
                "...",
                *keep_doc(doc[len(doc) - tail :], actual[len(actual) - tail :], jitter),
            ]
    return keep_doc([d for d in doc if d != "..."], actual, jitter)


def keep_doc(doc: list[str], actual: list[str], jitter: bool = False) -> list[str]:
    """The run's lines, with the doc's line wherever the two agree (see shown)."""
    sm = difflib.SequenceMatcher(
        a=[mask(d) for d in doc], b=[mask(a) for a in actual], autojunk=False
    )
    out: list[str] = []
    for op, a0, a1, b0, b1 in sm.get_opcodes():
        if op == "equal":
            out.extend(doc[a0:a1])
        elif jitter and op == "replace" and a1 - a0 == b1 - b0:
            pairs = zip(doc[a0:a1], actual[b0:b1], strict=True)
            out.extend(d if near(mask(d), mask(a)) else a for d, a in pairs)
        else:
            out.extend(actual[b0:b1])
    return out


DECIMAL = re.compile(r"[-+]?\d+\.\d+")


def near(doc: str, actual: str) -> bool:
    """The two lines are the same but for decimal figures one unit apart in their last digit."""
    if DECIMAL.sub("#", doc) != DECIMAL.sub("#", actual):
        return False
    for a, b in zip(DECIMAL.findall(doc), DECIMAL.findall(actual), strict=True):
        places = len(a.split(".")[1])
        if places != len(b.split(".")[1]):
            return False
        if abs(round(float(a) * 10**places) - round(float(b) * 10**places)) > 1:
            return False
    return True


def render(block: Block, outputs: list[list[str]]) -> list[str]:
    lines: list[str] = []
    for cmd, out in zip(block.commands, outputs, strict=True):
        lines.append("$ " + cmd.text)
        lines.extend(out)
    return lines


def doc_lines(block: Block) -> list[str]:
    return render(block, [c.output for c in block.commands])


def matches(doc: list[str], new: list[str]) -> bool:
    return [mask(x) for x in doc] == [mask(x) for x in new]


# --- running -----------------------------------------------------------------------------------


class Session:
    """One scratch directory and environment; the blocks of one page's session, in order."""

    def __init__(self, key: tuple[Path, str], steps: list[Step]):
        self.key = key
        self.steps = steps
        self.dir = Path(tempfile.mkdtemp(prefix="uktool-transcript-"))
        venv_bin = ROOT / ".venv" / "bin"
        env = {k: v for k, v in os.environ.items() if not k.startswith("UKTOOL_")}
        env["PATH"] = f"{venv_bin}{os.pathsep}{env.get('PATH', '')}"
        env["PYTHONUNBUFFERED"] = "1"
        env["XDG_CACHE_HOME"] = str(self.dir / ".cache")
        env["LC_ALL"] = "C.UTF-8"
        env["COLUMNS"] = "100"
        env.pop("VIRTUAL_ENV", None)
        self.env = env
        self.servers: list[subprocess.Popen[bytes]] = []
        self.ports: dict[str, str] = {}  # port shown in the doc -> real port
        self.results: dict[int, list[list[str]]] = {}  # id(block) -> outputs
        self.errors: list[str] = []
        self.failed: set[int] = set()  # id(block) of blocks with a failed command
        self.linked = False
        self.elapsed_s = 0.0

    def link(self, names: str) -> None:
        for name in names.split():
            target = self.dir / name
            if not target.exists():
                target.symlink_to(ROOT / name)
        self.linked = True

    def subst_in(self, text: str) -> str:
        for shown_port, real in self.ports.items():
            text = text.replace(f"127.0.0.1:{shown_port}", f"127.0.0.1:{real}")
        return text

    def subst_out(self, lines: list[str]) -> list[str]:
        out = []
        for ln in lines:
            for shown_port, real in self.ports.items():
                ln = ln.replace(f"127.0.0.1:{real}", f"127.0.0.1:{shown_port}")
            out.append(ln.replace(str(self.dir), "."))
        return out

    def run_command(
        self, text: str, where: str, answers: list[str] | None = None
    ) -> tuple[int, list[str]]:
        text = self.subst_in(text)
        words = shlex.split(text) if text.startswith("export ") else []
        if words and len(words) >= 2 and all("=" in w for w in words[1:]):
            for w in words[1:]:
                k, v = w.split("=", 1)
                self.env[k] = v
            return 0, []
        if answers:
            return self.run_answered(text, answers)
        try:
            proc = subprocess.run(
                ["bash", "-c", text],
                cwd=self.dir,
                env=self.env,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=subprocess.STDOUT,
                timeout=COMMAND_TIMEOUT_S,
            )
        except subprocess.TimeoutExpired:
            return -1, [f"<timed out after {COMMAND_TIMEOUT_S:.0f} s>"]
        return proc.returncode, self.subst_out(clean_output(proc.stdout.decode("utf-8", "replace")))

    def run_answered(self, text: str, answers: list[str]) -> tuple[int, list[str]]:
        """Run a command that asks questions: each time its output stops at a prompt
        (`... [Y/n]: `), type the next answer, shown after the prompt as a terminal echoes it."""
        proc = subprocess.Popen(
            ["bash", "-c", text],
            cwd=self.dir,
            env=self.env,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
        )
        assert proc.stdin is not None and proc.stdout is not None
        timer = threading.Timer(COMMAND_TIMEOUT_S, proc.kill)
        timer.start()
        buf = b""
        pending = list(answers)
        try:
            while chunk := os.read(proc.stdout.fileno(), 4096):
                buf += chunk
                if pending and PROMPT.search(buf.decode("utf-8", "replace")):
                    answer = pending.pop(0)
                    buf += answer.encode() + b"\n"
                    proc.stdin.write(answer.encode() + b"\n")
                    proc.stdin.flush()
            proc.stdin.close()
            code = proc.wait()
        finally:
            timer.cancel()
        return code, self.subst_out(clean_output(buf.decode("utf-8", "replace")))

    def serve(self, text: str, lines: int, as_port: str | None, where: str) -> list[str]:
        proc = subprocess.Popen(
            ["bash", "-c", "exec " + self.subst_in(text)],
            cwd=self.dir,
            env=self.env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        self.servers.append(proc)
        got: list[str] = []
        done = threading.Event()

        def pump() -> None:
            assert proc.stdout is not None
            for raw in iter(proc.stdout.readline, b""):
                if len(got) < lines:
                    got.append(raw.decode("utf-8", "replace"))
                    if len(got) == lines:
                        done.set()
            done.set()

        threading.Thread(target=pump, daemon=True).start()
        if not done.wait(SERVE_TIMEOUT_S) or len(got) < lines:
            raise TranscriptError(
                f"{where}: `{text}` printed {len(got)} of {lines} lines"
                f" before it {'exited' if proc.poll() is not None else 'stalled'}"
                f": {''.join(got)!r}"
            )
        if as_port:
            m = re.search(r"127\.0\.0\.1:(\d+)", got[0])
            if not m:
                raise TranscriptError(f"{where}: no TCP port in `{got[0].strip()}`")
            self.ports[as_port] = m.group(1)
        return self.subst_out(clean_output("".join(got)))

    def setup(self, step: Step) -> None:
        where = f"{rel(step.path)}:{step.line}"
        o = step.opts
        if "link" in o:
            self.link(o["link"])
        if not self.linked:
            self.link("examples")
        for pair in shlex.split(o.get("env", "")):
            k, v = pair.split("=", 1)
            self.env[k] = v
        if "run" in o:
            code, out = self.run_command(o["run"], where)
            if code != 0:
                raise TranscriptError(
                    f"{where}: setup `{o['run']}` exited {code}: " + "\n".join(out)
                )
        if "serve" in o:
            url = self.serve(o["serve"], 1, o.get("as-port"), where)[0]
            for shown_port, real in self.ports.items():
                url = url.replace(f"127.0.0.1:{shown_port}", f"127.0.0.1:{real}")
            if "export" in o:
                self.env[o["export"]] = url

    def run(self) -> None:
        started = time.monotonic()
        try:
            for step in self.steps:
                if not self.linked:
                    self.link("examples")
                if step.kind == "setup":
                    self.setup(step)
                elif step.kind == "file":
                    target = self.dir / step.opts["path"]
                    target.parent.mkdir(parents=True, exist_ok=True)
                    target.write_text(step.text, encoding="utf-8")
                elif step.block is not None and not step.block.skipped:
                    self.run_block(step.block)
        except TranscriptError as exc:
            self.errors.append(str(exc))
        finally:
            self.close()
            self.elapsed_s = time.monotonic() - started

    def run_block(self, block: Block) -> None:
        exits = {}
        for item in filter(None, block.opts.get("exit", "").split(",")):
            idx, code = item.split(":")
            exits[int(idx)] = int(code)
        outputs: list[list[str]] = []
        n = len(block.commands)
        for k, cmd in enumerate(block.commands, start=1):
            if "serve" in block.opts and k == n:
                out = self.serve(
                    cmd.text,
                    int(block.opts.get("lines", "1")),
                    block.opts.get("as-port"),
                    block.where,
                )
                outputs.append(out)
                continue
            answers = block.opts["answers"].split(",") if "answers" in block.opts else None
            t0 = time.monotonic()
            code, out = self.run_command(cmd.text, block.where, answers)
            if os.environ.get("TRANSCRIPTS_VERBOSE"):
                print(
                    f"{block.where}: {time.monotonic() - t0:.1f} s  $ {cmd.text}", file=sys.stderr
                )
            want = exits.get(k, 0)
            if code != want:
                self.failed.add(id(block))
                self.errors.append(
                    f"{block.where}: `$ {cmd.text}` exited with {code}, "
                    f"expected {want}:\n" + "\n".join(out)
                )
            outputs.append(out)
        self.results[id(block)] = [
            shown(c.output, out, "jitter" in block.opts)
            for c, out in zip(block.commands, outputs, strict=True)
        ]

    def close(self) -> None:
        for proc in self.servers:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
                try:
                    proc.wait(20)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait()
        shutil.rmtree(self.dir, ignore_errors=True)


def sessions_of(pages: dict[Path, list[Step]]) -> list[Session]:
    grouped: dict[tuple[Path, str], list[Step]] = {}
    for path, steps in pages.items():
        for step in steps:
            grouped.setdefault((path, step.opts.get("session", "main")), []).append(step)
    return [
        Session(key, steps)
        for key, steps in grouped.items()
        if any(s.block is not None and not s.block.skipped for s in steps)
    ]


@dataclass
class Outcome:
    checked: list[Block]
    skipped: list[Block]
    stale: list[tuple[Block, list[str]]]  # block and its new lines
    errors: list[str]
    failed: set[int] = field(default_factory=set)  # id(block): a command exited unexpectedly
    timings: list[tuple[str, float]] = field(default_factory=list)


def run_pages(
    paths: list[Path], jobs: int | None = None
) -> tuple[dict[Path, list[str]], dict[Path, list[Step]], Outcome]:
    texts: dict[Path, list[str]] = {}
    pages: dict[Path, list[Step]] = {}
    for p in paths:
        texts[p], pages[p] = parse_page(p)
    blocks = [s.block for steps in pages.values() for s in steps if s.block is not None]
    sessions = sessions_of(pages)
    with concurrent.futures.ThreadPoolExecutor(max_workers=jobs or max(1, len(sessions))) as ex:
        list(ex.map(Session.run, sessions))
    results: dict[int, list[list[str]]] = {}
    errors: list[str] = []
    outcome_failed: set[int] = set()
    for s in sessions:
        results.update(s.results)
        errors.extend(s.errors)
        outcome_failed.update(s.failed)
    outcome = Outcome(
        [b for b in blocks if not b.skipped],
        [b for b in blocks if b.skipped],
        [],
        errors,
        outcome_failed,
        [(f"{rel(k[0])} session {k[1]}", s.elapsed_s) for s in sessions for k in [s.key]],
    )
    for b in outcome.checked:
        if id(b) not in results:
            continue  # its session stopped at an error (reported)
        new = render(b, results[id(b)])
        if not matches(doc_lines(b), new):
            outcome.stale.append((b, new))
    return texts, pages, outcome


def diff(block: Block, new: list[str]) -> str:
    name = rel(block.path)
    return "".join(
        difflib.unified_diff(
            [x + "\n" for x in doc_lines(block)],
            [x + "\n" for x in new],
            f"{name} (transcript {block.name}, line {block.line}, in the doc)",
            f"{name} (transcript {block.name}, as run now)",
        )
    )


def write_back(texts: dict[Path, list[str]], outcome: Outcome) -> list[Path]:
    by_page: dict[Path, list[tuple[Block, list[str]]]] = {}
    for b, new in outcome.stale:
        if id(b) not in outcome.failed:  # a failed run is reported, never recorded
            by_page.setdefault(b.path, []).append((b, new))
    for path, items in by_page.items():
        lines = list(texts[path])
        for b, new in sorted(items, key=lambda x: -x[0].start):
            lines[b.start : b.end] = new
        path.write_text("\n".join(lines), encoding="utf-8")
    return sorted(by_page)


def summary(outcome: Outcome) -> str:
    per: dict[Path, list[int]] = {}
    for b in outcome.checked:
        per.setdefault(b.path, [0, 0])[0] += 1
    for b in outcome.skipped:
        per.setdefault(b.path, [0, 0])[1] += 1
    lines = [f"{len(outcome.checked)} transcript blocks checked, {len(outcome.skipped)} skipped"]
    for path, (c, s) in per.items():
        lines.append(f"  {rel(path)}: {c} checked, {s} skipped")
    for b in outcome.skipped:
        lines.append(f"  skipped {b.where}: {b.opts['reason']}")
    for name, secs in outcome.timings:
        lines.append(f"  {name}: {secs:.1f} s")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--check", action="store_true", help="exit 1 with a diff if a block is stale")
    mode.add_argument("--write", action="store_true", help="rewrite stale blocks in place")
    mode.add_argument("--list", action="store_true", help="list the blocks without running them")
    ap.add_argument("pages", nargs="*", type=Path, help="pages (default: every doc page)")
    args = ap.parse_args(argv)
    paths = [p.resolve() for p in args.pages] or page_paths()
    try:
        if args.list:
            for p in paths:
                for s in parse_page(p)[1]:
                    if s.block is not None:
                        b = s.block
                        state = f"skip: {b.opts['reason']}" if b.skipped else f"session {b.session}"
                        print(f"{b.where}: {len(b.commands)} commands, {state}")
            return 0
        texts, _, outcome = run_pages(paths)
    except TranscriptError as exc:
        print(f"transcripts: {exc}", file=sys.stderr)
        return 2
    for e in outcome.errors:
        print(f"transcripts: {e}", file=sys.stderr)
    if args.write:
        for path in write_back(texts, outcome):
            print(f"rewrote {rel(path)}")
    else:
        for b, new in outcome.stale:
            sys.stdout.write(diff(b, new))
    print(summary(outcome))
    if outcome.errors:
        return 1
    return 1 if (outcome.stale and args.check) else 0


if __name__ == "__main__":
    sys.exit(main())
