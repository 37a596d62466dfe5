"""Command line: argument parsing only; everything else is the package API.

taichi-drops [run] --preset NAME ...   a collision from a preset (the default command)
taichi-drops resume DIR              continue a run from its checkpoint
taichi-drops render RUN.h5 ...         video or frame strip of a finished run
taichi-drops sweep --we .. --x .. ...  parameter sweep on dask, with the regime map
taichi-drops regime-map DIR            redraw a sweep's regime map from its results
taichi-drops validate CASE ...         analytic validation cases (JSON + table)
taichi-drops compare RUN [--reference NAME]  a run against the Gerris VOF reference
taichi-drops bench ...                 particle-steps/s on the square-droplet case
taichi-drops presets                   list the presets
Bad input prints one line naming the field and what is allowed, and exits with status 2.
"""

from __future__ import annotations

import argparse
import os
import sys

from .config import ConfigError, choices
from .render import FIELDS, GAS_MODES
from .runtime import ARCHS
from .validation import CASES

COMMANDS = ("run", "resume", "render", "sweep", "regime-map", "validate", "compare", "bench",
            "presets")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, status 2, no usage dump
        self.exit(2, f"{self.prog}: error: {message}\n")


def _runtime_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("runtime")
    g.add_argument("--arch", default="cpu", choices=ARCHS,
                   help="Taichi backend (auto: a CUDA GPU if present, else the CPU); default cpu")
    g.add_argument("--fp", type=int, default=64, choices=(32, 64),
                   help="floating-point precision in bits; default 64")
    g.add_argument("--threads", type=int, default=None,
                   help="CPU threads (default: all cores)")
    g.add_argument("--max-memory", type=float, default=None, metavar="GIB",
                   help="memory a run may use, GiB (default: what the machine has free); runs "
                   "estimated to need more are refused before anything is allocated")


def _config_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override any config key as group.key=value (repeatable); "
                   "'taichi-drops presets --keys' lists them")
    p.add_argument("--asr", choices=("on", "off"), default=None,
                   help="adaptive resolution in the gas (the config key asr); off: uniform")


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="taichi-drops", description="Binary drop collisions (water in air, 2D) "
                 "with two-phase SPH. Units: drop diameter D, relative speed U, water density.")
    sub = ap.add_subparsers(dest="command", parser_class=_Parser)

    r = sub.add_parser("run", help="simulate a collision from a preset")
    r.add_argument("--preset", default=None,
                   help="preset name (see 'taichi-drops presets') or path to a TOML file")
    r.add_argument("--we", type=float, help="Weber number rho d_s u^2/sigma, > 0")
    r.add_argument("--x", type=float, help="impact parameter 2X/(d_l+d_s), in [0, 1)")
    r.add_argument("--delta", type=float, help="size ratio d_s/d_l, in (0, 1]")
    r.add_argument("--re", type=float, help="Reynolds number rho d_l u/mu_L, > 0 (default: "
                   "from the Ohnesorge number, 3.7e-3)")
    r.add_argument("--quality", choices=choices("quality"), default=None,
                   help="draft (default: 20 per large diameter or 10 per small one, 10 D x 6 D, "
                   "uniform) or paper (D/40 in 30 D x 20 D, ASR); explicit options win")
    r.add_argument("--resolution", type=int, help="particles per large-drop diameter, >= 6")
    r.add_argument("--t-end", type=float, help="end time in units D/U, > 0")
    r.add_argument("--out", default=None, help="output folder (default runs/PRESET)")
    r.add_argument("--overwrite", action="store_true",
                   help="replace a different run already in the output folder")
    r.add_argument("--output-interval", type=float, default=None,
                   help="time between particle snapshots in run.h5, D/U, > 0 (default 0.1)")
    r.add_argument("--checkpoint-interval", type=float, default=None,
                   help="time between checkpoints, D/U, > 0 (default 1)")
    r.add_argument("--gui", action="store_true",
                   help="show the run live in a GGUI window (needs a display and Vulkan; "
                   "otherwise falls back to video.mp4); keys: space pause, f field, g gas, "
                   "s screenshot, r restart; sliders for We, x, Delta")
    r.add_argument("--video", default=None, metavar="FIELDS",
                   help="after the run, write video.mp4 of these fields side by side "
                   "(comma-separated: velocity, pressure, phase, drop)")
    r.add_argument("--max-steps", type=int, default=None,
                   help="stop after this many outer steps, >= 1 (smoke tests; with --gui: frames)")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--no-picture", dest="picture", action="store_false",
                   help="do not write strip.png (six snapshots of the speed) at the end")
    _config_args(r)
    _runtime_args(r)

    rs = sub.add_parser("resume", help="continue a run from the checkpoint in its folder")
    rs.add_argument("dir", help="the run's output folder (holds checkpoint.h5)")
    rs.add_argument("--t-end", type=float, default=None, help="new end time, D/U, > 0")
    rs.add_argument("--quiet", action="store_true", help="no progress bar")
    rs.add_argument("--no-picture", dest="picture", action="store_false",
                    help="do not write strip.png at the end")
    _runtime_args(rs)

    rd = sub.add_parser("render", help="video (mp4, gif) or PNG strip of a run's snapshots")
    rd.add_argument("run", help="run.h5 or the run's folder")
    rd.add_argument("--field", default="velocity",
                    help=f"{', '.join(FIELDS)}; comma-separated for side-by-side "
                    "panels (e.g. velocity,pressure); default velocity")
    rd.add_argument("-o", "--output", default=None,
                    help="output file: .mp4, .gif, or .png / .pdf / .svg with --strip (default: "
                    "next to the "
                    "run, movie-FIELD.mp4)")
    rd.add_argument("--fps", type=int, default=10, help="frames per second, 1-60 (default 10)")
    rd.add_argument("--size", default="960x540",
                    help="frame size WxH in pixels per panel row (default 960x540)")
    rd.add_argument("--clim", default=None, metavar="LO,HI",
                    help="colour limits in the field's units (default: from the whole run)")
    rd.add_argument("--gas", default="faint", choices=GAS_MODES,
                    help="how to draw the gas (default faint)")
    rd.add_argument("--strip", type=int, default=0, metavar="N",
                    help="one PNG of N evenly spaced frames in a row, 2-20")
    rd.add_argument("--energy", action="store_true",
                    help="instead of frames, a figure of the run's energy budget (energies and "
                    "each force's work over time; default output energy.png)")
    rd.add_argument("--dpi", type=int, default=100,
                    help="strips: dots per inch, 50-600 (default 100: --size's height in "
                    "pixels; 300 gives three times the pixels); -o strip.pdf or .svg writes "
                    "vector graphics")
    rd.add_argument("--arrows", action="store_true",
                    help="draw the liquid velocity as arrows (1 U = 0.5 D, with a key)")

    sw = sub.add_parser("sweep", help="a resumable parameter sweep (dask.distributed) and its "
                        "regime map against Ashgriz-Poo")
    sw.add_argument("--we", default="3,10,20,30,53,80,120",
                    help="Weber numbers: a list 3,10,20 or a range start:stop:count; > 0")
    sw.add_argument("--x", default="0,0.2,0.4,0.6,0.8",
                    help="impact parameters (list or start:stop:count), in [0, 1)")
    sw.add_argument("--delta", default="1", help="size ratios (list or range), in (0, 1]")
    sw.add_argument("--quality", default="draft", choices=choices("quality"),
                    help="quality level of every case (default draft)")
    sw.add_argument("--preset", default="stretching",
                    help="base preset or TOML file whose other keys every case keeps")
    sw.add_argument("--t-end", type=float, default=None,
                    help="end time of every case, D/U (default: the preset's)")
    sw.add_argument("--out", required=True, help="sweep folder (cases, results, regime map)")
    sw.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="run on an existing Dask cluster (e.g. tcp://host:8786)")
    sw.add_argument("--workers", type=int, default=None,
                    help="local workers (default: cores / threads-per-case; 2 on a GPU)")
    sw.add_argument("--threads-per-case", type=int, default=1,
                    help="CPU threads of each case's Taichi process (default 1)")
    sw.add_argument("--arch", default="cpu", choices=ARCHS,
                    help="Taichi backend of the cases (default cpu)")
    sw.add_argument("--quiet", action="store_true", help="no progress bar")
    sw.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="config key (group.key=value) for every case (repeatable)")

    rm = sub.add_parser("regime-map", help="redraw a sweep's regime map and table")
    rm.add_argument("dir", help="the sweep folder")

    v = sub.add_parser("validate", help="run a validation case against its analytic value")
    v.add_argument("case", choices=(*CASES, "all"), metavar="CASE",
                   help="; ".join(f"{k}: {c.about}" for k, c in CASES.items()) +
                   "; all: every case (conservation comes with collision)")
    v.add_argument("--across", type=int, help="taylor-culick: particles across the sheet, an "
                   "even number >= 2 (default: 2, 4, 8 and 16)")
    v.add_argument("--sigma", type=float, help="laplace/oscillation: surface tension (units "
                   "rho_L U^2 D), > 0; default: the case's set")
    v.add_argument("--resolution", type=int, help="particles per diameter (default: the case's)")
    v.add_argument("--t-end", type=float, help="end time in units D/U (default: the case's)")
    v.add_argument("--json", default=None, help="write the results here (default "
                   "validation-results/CASE.json)")
    _config_args(v)
    _runtime_args(v)

    from .reference import names as reference_names

    c = sub.add_parser("compare", help="a collision run against the independent Gerris VOF "
                       "reference at its We and x: extents, t_breakup, main fragments, "
                       "satellites and debris side by side (JSON + overlay PNG)")
    c.add_argument("run", help="run.h5 or the run's folder")
    c.add_argument("--reference", default=None, choices=reference_names(),
                   help="reference run (default: every one at the run's We and x, the finest "
                   "first)")
    c.add_argument("--json", default=None, help="write the rows here (default "
                   "RUN/compare.json)")
    c.add_argument("--figure", default=None, help="overlay strip PNG (default "
                   "RUN/compare.png)")

    b = sub.add_parser("bench", help="particle-steps/s of the full step (square droplet), or "
                       "the ASR speed-up (two-drop box)")
    b.add_argument("--case", default="square", choices=("square", "asr"),
                   help="square: particle-steps/s at --sizes; asr: wall time per unit simulated "
                   "time of the 30 D x 20 D two-drop box at D/40, ASR on against off")
    b.add_argument("--sizes", default="20000,50000,100000",
                   help="comma-separated particle counts; default 20000,50000,100000")
    b.add_argument("--steps", type=int, default=None, help="timed acoustic steps per size "
                   "(square; default 200) or outer steps of each run (asr; default 20)")
    b.add_argument("--sim-time", type=float, default=None, metavar="T",
                   help="asr: run the ASR case from t = 0 to T D/U (T = 1: approach, impact "
                   "at t = gap, spreading) instead of --steps outer steps; the uniform case is "
                   "still timed over --steps and scaled per unit time")
    b.add_argument("--uniform-to-end", action="store_true",
                   help="asr with --sim-time: time the uniform case to T as well, like for like "
                   "across the impact (slow: about 2,500 s per D/U on 2 cores)")
    b.add_argument("--reference", default=None,
                   help="path of the reference probe script (../shared/bench/ti_probe.py)")
    b.add_argument("--pysph", default=None, metavar="PYTHON",
                   help="also run PySPH's square_droplet example (OpenMP) with this Python "
                   "interpreter, at the same sizes, and print the speed ratio")
    b.add_argument("--json", default=None, help="write the figures to this file")
    _config_args(b)
    _runtime_args(b)

    pr = sub.add_parser("presets", help="list the presets")
    pr.add_argument("--keys", action="store_true", help="list every config key instead")
    return ap


OVERVIEW = """\
taichi-drops {version}: binary collisions of water drops in air (2D), two-phase SPH with
adaptive resolution. Units: the drop diameter D, the relative speed U, the water density.

  taichi-drops --preset stretching      run a preset (see below); results in runs/PRESET/
  taichi-drops --we 30 --x 0.5          a custom case (other settings from 'stretching')
  taichi-drops render runs/stretching   a video of a run (--strip N: one PNG of N frames)
  taichi-drops --preset reflexive --gui watch a run live (needs a display and Vulkan)
  taichi-drops resume runs/stretching   continue an interrupted run
  taichi-drops sweep --we 5,30 --x 0,0.5 --out SWEEP   a regime map (Dask)
  taichi-drops compare runs/stretching  against the independent VOF reference
  taichi-drops validate all             the analytic validation cases

Presets:
{presets}

Every command has --help; 'taichi-drops presets --keys' lists every config key."""


def overview() -> str:
    from . import __version__, presets

    lines = "\n".join(f"  {n:24s} {d}" for n, d in presets.describe())
    return OVERVIEW.format(version=__version__, presets=lines)


def _parse(argv: list[str]) -> argparse.Namespace:
    if argv[0] not in (*COMMANDS, "-h", "--help"):
        argv = ["run", *argv]
    return build_parser().parse_args(argv)


def _fail(msg: str) -> int:
    msg = " ".join(msg.split())  # one line, whatever a message quotes
    print(f"taichi-drops: error: {msg if len(msg) <= 400 else msg[:400] + '...'}",
          file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv:  # no command: say what there is, run nothing
        print(overview())
        return 0
    if argv[0] in ("--version", "-V"):
        from . import __version__

        print(f"taichi-drops {__version__}")
        return 0
    try:
        args = _parse(argv)
    except SystemExit as e:  # argparse: --help (0) or a usage error (2, one line printed)
        return int(e.code or 0)
    try:
        if args.command == "presets":
            from . import presets

            if args.keys:
                from .config import docs

                for k, d, doc in docs():
                    print(f"{k:22s} {d!s:24s} {doc}")
            else:
                for name, desc in presets.describe():
                    print(f"{name:24s} {desc}")
            return 0
        cores = os.cpu_count() or 1
        if getattr(args, "threads", None) is not None and not 1 <= args.threads <= cores:
            raise ConfigError(f"threads: must be in [1, {cores}] on this machine, got "
                              f"{args.threads}")
        from . import commands

        return int(getattr(commands, args.command.replace("-", "_"))(args) or 0)
    except ConfigError as e:
        return _fail(str(e))
    except KeyboardInterrupt:
        print("taichi-drops: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `taichi-drops presets | head`
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as e:  # io.RunFileError: disk full, unwritable folder (not bad input)
        print(f"taichi-drops: error: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
