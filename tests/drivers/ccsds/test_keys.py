"""Key handling: keys come from the environment or owner-only files outside git.

Reference: the lookup order and permission rules stated in drivers/ccsds/keys.py
(modelled on OpenSSH's refusal of group/world-readable private keys).
"""

import os
import stat

import pytest

from drivers.ccsds.keys import generate_key, key_file_name, load_key, write_key_file


def test_key_from_environment_hex():
    key = generate_key()
    assert load_key(2, env={"BOLAS_KEY_2": key.hex()}) == key


def test_key_file_written_0600_and_read_back(tmp_path):
    key = generate_key()
    path = write_key_file(tmp_path / key_file_name(1), key)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert load_key(1, env={"BOLAS_KEY_DIR": str(tmp_path)}) == key
    assert load_key(1, env={"BOLAS_KEY_FILE_1": str(path)}) == key
    with pytest.raises(ValueError, match="exists"):
        write_key_file(path, key)


def test_world_readable_key_file_is_refused(tmp_path):
    path = write_key_file(tmp_path / "k.key", generate_key())
    os.chmod(path, 0o644)
    with pytest.raises(ValueError, match="mode 644"):
        load_key(1, key_file=path)


def test_key_inside_a_git_tree_is_refused(tmp_path):
    (tmp_path / ".git").mkdir()
    with pytest.raises(ValueError, match="git working tree"):
        write_key_file(tmp_path / "k.key", generate_key())
    bad = tmp_path / "k.key"
    bad.write_text(generate_key().hex())
    os.chmod(bad, 0o600)
    with pytest.raises(ValueError, match="git working tree"):
        load_key(1, key_file=bad)


@pytest.mark.parametrize(
    ("env", "match"),
    [
        ({}, "no key for module 3"),
        ({"BOLAS_KEY_3": "zz"}, "not hex"),
        ({"BOLAS_KEY_3": "00" * 8}, "shorter"),
    ],
)
def test_missing_or_bad_keys_name_the_source(env, match):
    with pytest.raises(ValueError, match=match):
        load_key(3, env=env)
