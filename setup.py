"""Maps the repo's top-level folders onto the `plansidecar` namespace.

The repo's top level shows the architecture (service/, client/, protocol/); installed, they
become plansidecar.service, plansidecar.client and plansidecar.protocol, so nothing generic
such as `client` lands top-level in site-packages. pyproject.toml holds everything else.
"""

from setuptools import find_packages, setup

FOLDERS = {"protocol": "plansidecar.protocol", "client": "plansidecar.client", "service": "plansidecar.service"}

package_dir: dict[str, str] = {}
packages: list[str] = []
for folder, name in FOLDERS.items():
    package_dir[name] = folder
    packages += [name] + [f"{name}.{sub}" for sub in find_packages(folder)]

setup(package_dir=package_dir, packages=packages)
