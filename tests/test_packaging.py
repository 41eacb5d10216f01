"""pyproject.toml stays free of setuptools' deprecation warnings (what scripts/setup.sh would print):
the license is an SPDX string, and every data folder of a package is listed as a package of its own."""

import pathlib
import tomllib

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_license_is_an_spdx_string_and_setuptools_new_enough():
    py = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert isinstance(py["project"]["license"], str)
    assert any(r.replace(" ", "").startswith("setuptools>=") and int(r.split(">=")[1].split(".")[0]) >= 77
               for r in py["build-system"]["requires"])


def test_every_data_folder_is_a_listed_package_with_its_data():
    py = tomllib.loads((ROOT / "pyproject.toml").read_text())
    st = py["tool"]["setuptools"]
    packages, dirs, data = set(st["packages"]), st["package-dir"], st["package-data"]
    for pkg, folder in dirs.items():
        for sub in sorted((ROOT / folder).iterdir()):
            if sub.is_dir() and not sub.name.startswith((".", "_")) and any(sub.glob("*.toml")):
                name = f"{pkg}.{sub.name}"
                assert name in packages, f"{sub.relative_to(ROOT)}: add {name} to [tool.setuptools] packages"
                assert "*.toml" in data.get(name, []), f"{name}: add its *.toml to package-data"
