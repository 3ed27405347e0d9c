"""The "did you mean" helper and the lookups that use it (robots, modules, configuration files)."""
import pytest

from modules import RobotConfigError, assemble, default_catalog
from modules.config_paths import find_config
from modules.errors import ConfigNotFoundError, ProtocolError
from modules.suggestions import close_names, did_you_mean


def test_close_names_best_first_case_insensitive_and_never_the_name_itself():
    names = ["indy7", "modman6", "modman7", "modman6_no_offset", "planar2"]
    assert close_names("indy8", names) == ["indy7"]
    assert close_names("MODMAN6", names)[0] == "modman6"  # the same name in another case first
    assert close_names("modman6", names) == ["modman7"]  # not itself
    assert close_names("xyz", names) == []
    assert len(close_names("modman", names, n=2)) == 2


def test_did_you_mean_text():
    assert did_you_mean("indy8", ["indy7", "planar2"]) == "; did you mean indy7?"
    assert did_you_mean("zzz", ["indy7"]) == ""


def test_robot_module_and_config_lookups_suggest():
    with pytest.raises(RobotConfigError, match=r"unknown robot 'indy8'; did you mean indy7\?"):
        assemble("indy8")
    with pytest.raises(ProtocolError, match=r"unknown module name 'SmalA'; did you mean SmallA"):
        assemble("Base-SmalA-Dummy")
    with pytest.raises(KeyError, match=r"unknown module 'Torse'; did you mean Torso"):
        default_catalog().get("Torse")
    with pytest.raises(ConfigNotFoundError,
                       match=r"no robots file 'modman8.yaml'; did you mean modman[67], modman[67]\?"):
        find_config("robots", "modman8")
