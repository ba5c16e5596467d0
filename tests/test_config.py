import dataclasses
from typing import Literal

import pytest

from overact_pin.config import dump_toml, from_mapping, load_toml
from overact_pin.exceptions import ConfigError, InvalidInput
from overact_pin.maneuvers import PAPER_Q0, ManeuverSuite
from overact_pin.pipeline.schema import (
    GAConfig,
    SearchConfig,
    SuiteConfig,
    TuningConfig,
    load_tuning_config,
)
from overact_pin.robot_spec import RobotSpec


@dataclasses.dataclass(frozen=True)
class _Inner:
    gain: float = 1.0
    names: list[str] = dataclasses.field(default_factory=list)


@dataclasses.dataclass(frozen=True)
class _Schema:
    count: int = 3
    mode: Literal["a", "b"] = "a"
    flag: bool = False
    limit: float | None = None
    pair: tuple[float, float] = (0.0, 1.0)
    table: dict[str, tuple[float, ...]] = dataclasses.field(default_factory=dict)
    inner: _Inner = dataclasses.field(default_factory=_Inner)

    def __post_init__(self) -> None:
        if self.count > 100:
            raise InvalidInput(f"count = {self.count}, expected <= 100", name="count")


@dataclasses.dataclass(frozen=True)
class _Required:
    path: str


def _write(tmp_path, text):
    path = tmp_path / "c.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_load_valid_file(tmp_path):
    path = _write(tmp_path, """
count = 5
mode = "b"
flag = true
limit = 2
pair = [1, 2.5]

[table]
"x[0]" = [1.0, 2]

[inner]
gain = 3
names = ["p", "q"]
""")
    cfg = load_toml(path, _Schema)
    assert cfg == _Schema(count=5, mode="b", flag=True, limit=2.0, pair=(1.0, 2.5),
                          table={"x[0]": (1.0, 2.0)}, inner=_Inner(gain=3.0, names=["p", "q"]))
    assert isinstance(cfg.limit, float) and isinstance(cfg.pair, tuple)
    assert load_toml(_write(tmp_path, ""), _Schema) == _Schema()


@pytest.mark.parametrize(("text", "match"), [
    ("cuont = 3", r"unknown key 'cuont' \(did you mean 'count'\?\); valid keys: count, mode, "
                  r"flag, limit, pair, table, inner"),
    ("[inner]\ngian = 2.0", r"unknown key 'inner.gian' \(did you mean 'gain'\?\); valid keys "
                            r"in \[inner\]: gain, names"),
    ("zzz = 1", r"unknown key 'zzz'; valid keys"),
    ('count = "three"', r"key 'count' = 'three' has type str, expected int"),
    ("count = 3.0", r"key 'count' = 3.0 has type float, expected int"),
    ("count = true", r"key 'count' = True has type bool, expected int"),
    ("flag = 1", r"key 'flag' = 1 has type int, expected bool"),
    ('limit = "x"', r"key 'limit' = 'x' has type str, expected float"),
    ('mode = "c"', r"key 'mode' = 'c', expected one of 'a', 'b'"),
    ("pair = [1.0]", r"key 'pair' = \[1.0\] has 1 entries, expected 2"),
    ('pair = [1.0, "x"]', r"key 'pair\[1\]' = 'x' has type str, expected float"),
    ("inner = 3", r"key 'inner' = 3 has type int, expected a table \[inner\]"),
    ('[inner]\nnames = "p"', r"key 'inner.names' = 'p' has type str, expected a list of str"),
    ("[table]\nk = 1.0", r"key 'table.k' = 1.0 has type float, expected a list of float"),
    ("count = 500", r"invalid value in the top level: count = 500, expected <= 100"),
    ("count = [", r"invalid TOML"),
])
def test_invalid_files_name_the_key(tmp_path, text, match):
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError, match=match) as info:
        load_toml(path, _Schema)
    assert str(info.value).startswith(str(path))


def test_missing_file_and_required_keys(tmp_path):
    with pytest.raises(ConfigError, match=r"config file '.*nope.toml' not found"):
        load_toml(tmp_path / "nope.toml", _Schema)
    with pytest.raises(ConfigError, match=r"missing required key 'path'"):
        from_mapping({}, _Required)
    with pytest.raises(TypeError, match=r"schema must be a dataclass type"):
        from_mapping({}, dict)  # type: ignore[arg-type]


def test_tuning_config_defaults_and_tables(tmp_path):
    cfg = load_tuning_config(None)
    assert cfg == TuningConfig()
    assert (cfg.ga.generations, cfg.ga.population, cfg.ga.workers) == (10, 40, 1)
    assert cfg.search == SearchConfig(form="full", decades=2.0, bounds={})
    path = _write(tmp_path, """
[robot]
example_robot_data = "panda"
ee_frame = "panda_hand_tcp"

[suite]
n_directions = 12
t_max = 2

[search]
form = "tied"
bounds = { Rd_m3 = [-4, -1] }

[ga]
seed = 5
""")
    cfg = load_tuning_config(path)
    assert cfg.robot == RobotSpec(example_robot_data="panda", ee_frame="panda_hand_tcp")
    assert cfg.suite == SuiteConfig(n_directions=12, t_max=2.0)
    assert cfg.search.bounds == {"Rd_m3": (-4.0, -1.0)} and cfg.ga == GAConfig(seed=5)


def test_tuning_config_typo_and_robot_errors(tmp_path):
    with pytest.raises(ConfigError, match=r"unknown key 'suite.n_direction' \(did you mean "
                                          r"'n_directions'\?\)"):
        load_tuning_config(_write(tmp_path, "[suite]\nn_direction = 12\n"))
    with pytest.raises(ConfigError, match=r"key 'search.form' = 'diag', expected one of 'full'"):
        load_tuning_config(_write(tmp_path, '[search]\nform = "diag"\n'))
    # no ee_frame: the loader's default (issue 17 item 1)
    spec = load_tuning_config(_write(tmp_path, '[robot]\nexample_robot_data = "panda"\n')).robot
    assert spec.ee_frame is None
    with pytest.raises(ConfigError, match=r"'fixed_base' applies to 'urdf' or"):
        load_tuning_config(_write(tmp_path, '[robot]\nfixed_base = true\n'))


def test_relative_urdf_is_relative_to_the_config_file(tmp_path):
    (tmp_path / "sub").mkdir()
    path = tmp_path / "sub" / "t.toml"
    path.write_text('[robot]\nurdf = "arm.urdf"\nee_frame = "ee"\n', encoding="utf-8")
    assert load_tuning_config(path).robot.urdf == str(tmp_path / "sub" / "arm.urdf")


def test_suite_config_builds_the_suite(planar):
    suite = SuiteConfig(n_directions=6, speed=0.5).build(planar, None)
    assert suite == ManeuverSuite(q0=PAPER_Q0, n_directions=6, speed=0.5)  # q0 recorded


def test_dump_roundtrip(tmp_path):
    cfg = TuningConfig(
        robot=RobotSpec(example_robot_data="panda", ee_frame="panda_hand_tcp",
                        q0=(0.1,) * 7),
        suite=SuiteConfig(n_directions=8, t_max=2.5),
        search=SearchConfig(form="tied", bounds={"Qd_v1": (-5.0, -3.0)}),
        ga=GAConfig(generations=2, dask="tcp://127.0.0.1:8786"),
    )
    text = dump_toml(cfg)
    assert '"tcp://127.0.0.1:8786"' in text and "[search.bounds]" in text
    assert load_toml(_write(tmp_path, text), TuningConfig) == cfg
    weird = _Schema(table={'a "b"': (1.0,)}, inner=_Inner(names=["x\\y"]))
    assert load_toml(_write(tmp_path, dump_toml(weird)), _Schema) == weird


@pytest.mark.parametrize("name", ["GAConfig", "SearchConfig", "SuiteConfig", "TuningConfig",
                                  "load_tuning_config"])
def test_moved_schema_names_still_import_from_config_with_a_warning(name):
    import overact_pin.config as config
    import overact_pin.pipeline.schema as schema

    with pytest.warns(DeprecationWarning, match=rf"config\.{name} moved to overact_pin\.pipel"):
        value = getattr(config, name)
    assert value is getattr(schema, name)
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        config.nope  # noqa: B018
