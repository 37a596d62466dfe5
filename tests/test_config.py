"""Config strictness and the command line's bad-input contract (one line, exit status 2)."""

import subprocess
import sys

import pytest

from taichi_drops import config, presets
from taichi_drops.config import ConfigError


def test_defaults_are_water_air():
    c = config.make()
    assert c.rho_gas == pytest.approx(1.2 / 998)
    assert c.mu_gas / c.mu_liquid == pytest.approx(1.8e-5 / 1.0e-3)
    assert c.sigma == pytest.approx(1 / 30)
    assert c.reynolds == pytest.approx(30**0.5 / 3.7e-3)


@pytest.mark.parametrize("bad, field", [
    (dict(we=0), "we"), (dict(x=1.0), "x"), (dict(x=-0.1), "x"), (dict(delta=0), "delta"),
    (dict(delta=1.5), "delta"), (dict(resolution=3), "resolution"), (dict(t_end=-1), "t_end"),
    (dict(wee=3), "wee"), (dict(resolution="many"), "resolution"), (dict(box="1"), "box"),
    (dict(pressure="magic"), "pressure"), (dict(box=(0.3, 0.3)), "box"),
    (dict(asr=True, asr_gamma_s=0.9), "asr_gamma_s"), (dict(asr="maybe"), "asr"),
    (dict(asr=True, asr_gamma_s=1.1, asr_gamma_m=0.6), "asr_gamma_s"),
    (dict(asr=True, asr_fine=3.0), "asr_fine"), (dict(asr=True, asr_ds_max=0.01), "asr_ds_max"),
    (dict(asr=True, asr_ds_max=1.5), "asr_ds_max"),
])
def test_bad_values_name_the_field(bad, field):
    name = config.qualified(field) if field in config.KEYS else field
    with pytest.raises(ConfigError, match=f"^{name}:"):
        config.make(**bad)


def test_did_you_mean():
    with pytest.raises(ConfigError, match=r"did you mean 'numerics\.resolution'"):
        config.make(resolutoin=20)


def test_presets_all_load():
    names = presets.names()
    for n in ("coalescence", "reflexive", "satellites", "offcentre-coalescence",
              "offcentre-separation", "stretching", "unequal", "unequal-quarter",
              "unequal-stretching"):
        assert n in names
        cfg = presets.load(n)
        assert cfg.description


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "taichi_drops", *args], capture_output=True,
                          text=True, timeout=120)


@pytest.mark.parametrize("args, needle", [
    (["--preset", "nope"], "unknown preset"),
    (["--preset", "stretching", "--we", "-3"], "we:"),
    (["--preset", "stretching", "--set", "case.x=1.2"], "x:"),
    (["--preset", "stretching", "--set", "sigmaa=1"], "unknown config key"),
    (["validate", "nothing"], "argument CASE: invalid choice"),
    (["bench", "--sizes", "ten"], "sizes:"),
    (["--preset", "stretching", "--asr", "sometimes"], "--asr"),
    (["bench", "--case", "asr", "--set", "adaptivity.asr_k=1"], "asr_k:"),
    (["bench", "--case", "asr", "--sim-time", "0"], "sim-time:"),
])
def test_cli_bad_input_one_line_status_2(args, needle, tmp_path):
    p = _cli(*args, "--out", str(tmp_path / "o")) if args[0] == "--preset" else _cli(*args)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], p.stderr
    assert "Traceback" not in p.stderr
    assert not (tmp_path / "o").exists()


def test_cli_presets_lists_names():
    p = _cli("presets")
    assert p.returncode == 0 and "stretching" in p.stdout and "Fig. 11" in p.stdout


def test_cli_run_smoke(tmp_path):
    out = tmp_path / "run"
    p = _cli("--preset", "stretching", "--max-steps", "3", "--quiet", "--resolution", "10",
             "--out", str(out), "--threads", "2")
    assert p.returncode == 0, p.stderr
    import json

    s = json.loads((out / "summary.json").read_text())
    assert s["outer_steps"] == 3 and s["particles"] > 0
    assert json.loads((out / "config.json").read_text())["we"] == 53.0
    # the first look at a run: a strip of its snapshots, its path printed
    assert f"picture: {out / 'strip.png'}" in p.stdout
    import imageio.v3 as iio

    img = iio.imread(out / "strip.png")
    assert img.ndim == 3 and img.shape[1] > img.shape[0] and img.std() > 10


def test_bare_command_and_version_run_nothing(tmp_path):
    p = subprocess.run([sys.executable, "-m", "taichi_drops"], capture_output=True, text=True,
                       cwd=tmp_path, timeout=60)
    assert p.returncode == 0 and "--preset stretching" in p.stdout and "Fig. 11" in p.stdout
    assert not (tmp_path / "runs").exists()
    p = _cli("--version")
    from taichi_drops import __version__

    assert p.returncode == 0 and p.stdout.strip() == f"taichi-drops {__version__}"


def test_a_run_without_a_preset_is_labelled_custom(tmp_path):
    import json

    out = tmp_path / "c"
    p = _cli("--we", "5", "--x", "0.2", "--max-steps", "2", "--quiet", "--resolution", "10",
             "--out", str(out), "--threads", "2", "--no-picture")
    assert p.returncode == 0, p.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["preset"] == "custom-we5-x0.2" and "Fig." not in s["description"]
    assert s["description"].startswith("custom case: we 5, x 0.2")
    assert not (out / "strip.png").exists()


def test_cli_validate_kernel_writes_json(tmp_path):
    import json

    out = tmp_path / "k.json"
    p = _cli("validate", "kernel", "--json", str(out), "--threads", "2")
    assert p.returncode == 0, p.stderr
    rows = json.loads(out.read_text())
    assert rows and all({"measured", "expected", "rel_error", "passed"} <= set(r) for r in rows)
    assert all(r["passed"] for r in rows)


def test_quality_levels_and_precedence():
    draft = presets.load("stretching")
    assert (draft.quality, draft.resolution, draft.box, draft.asr) == ("draft", 20, (14.0, 6.0),
                                                                       False)
    paper = presets.load("stretching", quality="paper")
    assert (paper.resolution, paper.box, paper.asr) == (40, (30.0, 20.0), True)
    # a preset's own draft box wins over draft's, but not over an explicit --quality paper
    assert presets.load("reflexive").box == (10.0, 8.0)
    assert presets.load("reflexive", quality="paper").box == (30.0, 20.0)
    # at least 10 particles per small diameter; explicit options win over the level
    assert presets.load("unequal-quarter").resolution == 40
    assert presets.load("stretching", quality="paper", resolution=30).resolution == 30


def test_a_quality_level_brings_its_numbers_in_make():
    p = config.make(quality="paper")
    assert (p.resolution, tuple(p.box), p.asr) == (40, (30.0, 20.0), True)
    d = config.make(quality="draft", delta=0.5)
    assert (d.resolution, tuple(d.box), d.asr) == (20, (10.0, 6.0), False)
    assert config.make(quality="draft", delta=0.25).resolution == 40  # 10 per small drop
    assert config.make(quality="paper", resolution=30, box=(20, 10)).resolution == 30
    assert config.make().resolution == 20 and not config.make().asr
    plain = config.make()  # the defaults are the draft level (one default box)
    assert {k: getattr(plain, k) for k in config.QUALITY["draft"]} == config.QUALITY["draft"]
    with pytest.raises(ConfigError, match="quality"):
        config.make(quality="best")


def test_a_saved_config_reads_as_it_ran():
    """A config.json written before initial_pressure existed ran from zero pressure in the drops;
    today's default (laplace) applies only to new runs. Keys it has are kept."""
    old = config.to_dict(config.make())
    del old["initial_pressure"]
    assert config.make(**old).initial_pressure == "laplace"
    assert config.saved(old).initial_pressure == "zero"
    assert config.saved({**old, "initial_pressure": "laplace"}).initial_pressure == "laplace"
    assert config.saved(old, t_end=3.0).t_end == 3.0
    with pytest.raises(ConfigError, match="initial_pressure"):
        config.saved({**old, "initial_pressure": "high"})


def test_keys_are_grouped_and_take_group_dot_key_names():
    assert sorted(config.GROUP_OF) == sorted(config.KEYS)  # each key in exactly one group
    assert set(config.GROUPS) == {"case", "numerics", "physics", "adaptivity", "output",
                                  "analysis"}
    assert config.make(**{"case.we": 53, "adaptivity.asr_k": 5}).asr_k == 5.0
    assert config.make(**{"physics.surface-tension": "none"}).sigma == 0.0
    assert config.resolve("we") == ("we", True)  # the flat name: accepted, flagged
    with pytest.raises(ConfigError, match=r"^physics\.we: we is in group case \(write case\.we\)"):
        config.make(**{"physics.we": 53})
    with pytest.raises(ConfigError, match="did you mean 'numerics'"):
        config.make(**{"numeric.resolution": 20})
    with pytest.raises(ConfigError, match=r"did you mean 'case\.gap'"):
        config.make(**{"case.gapp": 0.2})
    assert config.docs()[0][0] == "case.case"


def test_presets_are_written_by_group_and_a_flat_file_still_loads(tmp_path):
    for n in presets.names():
        keys = config.read_toml(presets.path_of(n))
        assert keys and all("." in k for k in keys), (n, keys)
    flat = tmp_path / "flat.toml"
    flat.write_text('we = 5.0\nx = 0.2\n[numerics]\nresolution = 12\n')
    cfg = presets.load(str(flat))
    assert (cfg.we, cfg.x, cfg.resolution) == (5.0, 0.2, 12)
    assert config.flat_note(list(config.read_toml(flat)), "flat.toml") == (
        "note: flat config names in flat.toml are deprecated; write group.key "
        "(we -> case.we, x -> case.x)")


def test_cli_flat_set_names_work_with_one_deprecation_line(tmp_path):
    out = tmp_path / "k.json"
    p = _cli("validate", "kernel", "--json", str(out), "--threads", "1", "--set", "we=20",
             "--set", "case.x=0.1")
    assert p.returncode == 0, p.stderr
    notes = [ln for ln in p.stderr.splitlines() if ln.startswith("note:")]
    assert notes == ["note: flat config names in --set are deprecated; write group.key "
                     "(we -> case.we)"]
    p = _cli("validate", "kernel", "--json", str(out), "--threads", "1", "--set", "case.we=20")
    assert p.returncode == 0 and "note:" not in p.stderr, p.stderr
