"""The parameter table's JSON cache gives exactly what tomllib gives, and only for the TOML it came from."""
import json
import shutil
import tomllib

from truck_crane import parameters as P


def _copy_table(tmp_path):
    shutil.copy(f"{P.DATA_DIR}/{P.TABLE_FILE}", tmp_path / P.TABLE_FILE)
    return tmp_path


def _typed(x):
    """Values with their types, so that 3 and 3.0 differ."""
    if isinstance(x, dict):
        return {k: _typed(v) for k, v in x.items()}
    return (type(x).__name__, x)


def test_cache_is_the_toml_parse(tmp_path):
    d = _copy_table(tmp_path)
    expected = tomllib.loads((d / P.TABLE_FILE).read_text())
    first = P.parse_table(str(d))                      # no cache yet: parses and writes it
    assert (d / P.CACHE_FILE).is_file()
    second = P.parse_table(str(d))                     # from the cache
    assert _typed(first) == _typed(expected)
    assert _typed(second) == _typed(expected)


def test_stale_cache_is_ignored(tmp_path):
    d = _copy_table(tmp_path)
    P.parse_table(str(d))
    text = (d / P.TABLE_FILE).read_text()
    old = 'mass = { value = '
    assert old in text
    i = text.index(old) + len(old)
    j = text.index(",", i)
    (d / P.TABLE_FILE).write_text(text[:i] + "1234.5" + text[j:])
    groups = P.parse_table(str(d))
    changed = [g for g, entries in groups.items() if entries.get("mass", {}).get("value") == 1234.5]
    assert len(changed) == 1
    assert json.loads((d / P.CACHE_FILE).read_text())["groups"] == groups   # rewritten


def test_broken_cache_is_ignored(tmp_path):
    d = _copy_table(tmp_path)
    expected = tomllib.loads((d / P.TABLE_FILE).read_text())
    for junk in (b"\x00\xff not json", b"[1, 2, 3]", b'{"toml_crc32": 1, "groups": {}}',
                 json.dumps({"toml_crc32": "x", "groups": []}).encode()):
        (d / P.CACHE_FILE).write_bytes(junk)
        assert _typed(P.parse_table(str(d))) == _typed(expected)


def test_package_table_matches_its_toml():
    expected = tomllib.loads(open(f"{P.DATA_DIR}/{P.TABLE_FILE}", encoding="utf-8").read())
    names = {f"{g}.{k}" for g, entries in expected.items() for k in entries}
    assert set(P.PARAMETERS) == names
    for g, entries in expected.items():
        for k, e in entries.items():
            p = P.PARAMETERS[f"{g}.{k}"]
            assert (p.value, p.min, p.max, p.unit) == (e["value"], e["min"], e["max"], e["unit"])
