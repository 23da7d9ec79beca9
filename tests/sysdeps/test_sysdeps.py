"""``make deps``: which system packages are missing, the one line that says how to install them."""

from pathlib import Path

from sensemap_bench import sysdeps


def fake_path(tmp_path: Path, names: list[str]) -> str:
    for name in names:
        exe = tmp_path / name
        exe.write_text("#!/bin/sh\n")
        exe.chmod(0o755)
    return str(tmp_path)


def test_a_package_is_found_by_its_executable_on_path(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", fake_path(tmp_path, ["chromium"]))
    assert sysdeps.binary("chromium") == str(tmp_path / "chromium")
    assert sysdeps.missing(["chromium", "chromium-driver"]) == ["chromium-driver"]


def test_the_instruction_names_the_packages_and_the_exact_command(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.setattr(sysdeps.os, "geteuid", lambda: 1000)
    line = sysdeps.problem("chromium", "chromium-driver")
    assert line == (
        "missing system package(s) chromium, chromium-driver: run `make deps` (as root) or "
        "`sudo apt-get install -y chromium chromium-driver`"
    )
    assert "\n" not in line
    monkeypatch.setenv("PATH", fake_path(tmp_path, ["chromium", "chromedriver"]))
    assert sysdeps.problem("chromium", "chromium-driver") is None


def test_install_without_root_prints_the_command_and_fails(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("PATH", str(tmp_path))
    monkeypatch.setattr(sysdeps.os, "geteuid", lambda: 1000)
    ran = []
    monkeypatch.setattr(sysdeps.subprocess, "run", lambda *a, **k: ran.append(a))
    assert sysdeps.install(["chromium"]) == 1
    assert capsys.readouterr().err.strip() == f"error: {sysdeps.instruction(['chromium'])}"
    assert ran == []  # nothing attempted


def test_install_as_root_uses_apt_get_and_checks_again(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", fake_path(tmp_path, ["apt-get"]))
    monkeypatch.setattr(sysdeps.os, "geteuid", lambda: 0)
    ran = []

    def apt(cmd, **kwargs):
        ran.append(cmd)
        if "install" in cmd:
            fake_path(tmp_path, ["chromedriver"])
        return type("Done", (), {"returncode": 0})()

    monkeypatch.setattr(sysdeps.subprocess, "run", apt)
    assert sysdeps.install(["chromium-driver"]) == 0
    assert [c[0] for c in ran] == ["apt-get", "apt-get"]
    assert ran[0][-2:] == ["update", "-qq"] and ran[1][-4:] == ["install", "-y", "-qq", "chromium-driver"]
