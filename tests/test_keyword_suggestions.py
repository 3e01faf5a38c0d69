"""A mistyped keyword is answered with the closest options ("did you mean `width`?"), and the
list of the options names only real keywords."""

import re

import pytest
from linefollow import LineFollowEnv, config


def refusal(**kwargs):
    with pytest.raises(TypeError) as e:
        config.build_config(kwargs)
    return str(e.value)


def test_widht_is_answered_with_did_you_mean_width():
    msg = refusal(widht=80)
    assert msg.startswith(
        "LineFollowEnv.__init__() got an unexpected keyword argument 'widht'; did you mean `width`"
    ), msg


def test_the_env_itself_suggests_the_keyword_before_starting_a_server():
    with pytest.raises(TypeError, match=r"'widht'; did you mean `width`"):
        LineFollowEnv(widht=80)


def test_the_list_of_options_names_only_keywords_that_are_accepted():
    listed = re.search(r"\(environment options are: (.*)\)$", refusal(widht=80))
    assert listed, refusal(widht=80)
    names = listed.group(1).split(", ")
    assert "<section>_<field>" not in names
    assert names == sorted(names) and len(names) > 50
    for name in names:
        assert config.is_keyword(name), name


def test_a_keyword_like_no_option_gets_pythons_words_and_no_guess():
    msg = refusal(frameskip=4)
    assert "did you mean" not in msg
    assert msg.startswith(
        "LineFollowEnv.__init__() got an unexpected keyword argument 'frameskip' (environment"
    ), msg


def test_several_mistyped_keywords_each_get_their_suggestion():
    msg = refusal(widht=80, hieght=60, zzz=1)
    assert "(and 'hieght', 'zzz')" in msg
    assert "`width`" in msg.split("for 'widht'")[0]
    assert "`height` for 'hieght'" in msg
    assert "for 'zzz'" not in msg


def test_a_mistyped_key_of_a_section_dict_or_of_config_gets_its_suggestion():
    assert "unknown key 'tilt' in camera=; did you mean `tilt_deg`?" in refusal(
        camera=dict(tilt=40)
    )
    assert "unknown key 'camra' in config=; did you mean `camera`?" in refusal(config={"camra": {}})
