#!/usr/bin/env bash
# CycloneDDS 0.10 (the Go2's DDS) from Debian's packages, and its Python binding (PyPI `cyclonedds` 0.10.2,
# which has no wheel for this Python) built against it, for the fake Go2 on Unitree's SDK
# (tests/interop/go2_fake.py). Does nothing where the binding already imports.
set -euo pipefail
python3 -c "import cyclonedds.domain" 2>/dev/null && exit 0
if ! dpkg -s cyclonedds-dev >/dev/null 2>&1; then
  apt-get install -y --no-install-recommends cyclonedds-dev cyclonedds-tools >/dev/null 2>&1 ||
    { apt-get update -qq && apt-get install -y --no-install-recommends cyclonedds-dev cyclonedds-tools >/dev/null; }
fi
# The binding's build looks for CYCLONEDDS_HOME/{include,bin,lib/libddsc.so}; Debian splits them.
home=$(mktemp -d)
lib=$(dirname "$(dpkg -L libddsc0debian | grep -m1 '/libddsc\.so')")
mkdir -p "$home/lib"
ln -s /usr/include "$home/include"
ln -s /usr/bin "$home/bin"
ln -s "$lib"/libddsc.so* "$lib"/libcycloneddsidl.so* "$home/lib/"
CYCLONEDDS_HOME="$home" python3 -m pip install --quiet --disable-pip-version-check --no-deps cyclonedds==0.10.2
python3 -c "import cyclonedds.domain"
