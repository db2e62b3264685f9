# SPDX-License-Identifier: GPL-3.0-or-later
# Photo Resection. `make test` runs every test; `make demo` solves the sample scenes in Blender.
# Every environment is created here from pinned requirements, so a fresh clone needs only Python 3.11
# (`python3`), Python 3.13 (pyenv) and the package registries.

PYTHON ?= python3
PY313 ?= $(shell pyenv prefix 3.13.0 2>/dev/null)/bin/python3
VERSION := $(shell sed -n 's/^version = "\(.*\)"/\1/p' blender_manifest.toml)
ZIP := dist/photo_resection-$(VERSION).zip
VENV_PYTHON = $(PYTHON)
VENV_VERSION = 3.11
PIP := -m pip install --quiet --disable-pip-version-check
SOURCES := blender_manifest.toml __init__.py $(wildcard addon/*.py core/*.py core/*/*.py wheels/*.whl)

.PHONY: test lint test-core test-numpy124 test-blender test-gui \
	build demo bench screenshots clean

# Virtual environments: .venv (tests, lint, bench) and .venv-NAME from requirements/NAME.txt (np124:
# the oldest numpy; bpyXY: Blender as a module; cvnew: the newest OpenCV, for the benchmark).
# bpy 5.3 needs Python 3.13, the others 3.11.
define make_venv
	$(VENV_PYTHON) -c 'import sys; v = "%d.%d" % sys.version_info[:2]; assert v == "$(VENV_VERSION)", v'
	$(VENV_PYTHON) -m venv $(@D)
	$(@D)/bin/python $(PIP) -r $<
	touch $@
endef

.venv/.installed: requirements/test.txt
	$(make_venv)

.venv-%/.installed: requirements/%.txt
	$(make_venv)

# Never deleted as an intermediate of the test-bpy% chain.
.PRECIOUS: .venv-%/.installed

.venv-bpy53/.installed: VENV_PYTHON = $(PY313)
.venv-bpy53/.installed: VENV_VERSION = 3.13

test: lint test-core test-numpy124 test-blender test-gui

lint: .venv/.installed
	.venv/bin/ruff check .
	.venv/bin/ruff format --check .

# The core suite, and every example in the core's docstrings (doctest).
test-core: .venv/.installed
	.venv/bin/python -m pytest tests/core
	.venv/bin/python -m pytest -q --doctest-modules core

test-numpy124: .venv-np124/.installed
	.venv-np124/bin/python -m pytest -q tests/core

# Each Blender module runs the core suite and the Blender suite in one process (bpy imported first).
test-blender: test-bpy42 test-bpy50 test-bpy53

test-bpy%: .venv-bpy%/.installed $(ZIP)
	PR_ZIP=$(ZIP) .venv-bpy$*/bin/python -m pytest -q tests/blender tests/core

# Real Blender 4.3 GUI in a Debian trixie chroot under Xvfb (needs root; the chroot is reused).
test-gui: .venv/.installed $(ZIP)
	PR_ZIP=$(ZIP) .venv/bin/python -m pytest -q tests/gui

# The user guide's screenshots (README.md), taken from the real GUI by the test above.
screenshots: test-gui
	mkdir -p docs/screenshots
	rm -f docs/screenshots/[0-9][0-9]-*.png
	cp build/gui/[0-9][0-9]-*.png docs/screenshots/

# The installable extension, built and validated by Blender's own extension tool.
build: $(ZIP)

$(ZIP): .venv/.installed .venv-bpy50/.installed $(SOURCES)
	mkdir -p dist
	.venv/bin/python $$(find .venv-bpy50 -name blender_ext.py | head -1) build --source-dir . --output-dir dist
	.venv/bin/python $$(find .venv-bpy50 -name blender_ext.py | head -1) validate $@

demo: .venv/.installed .venv-bpy50/.installed $(ZIP)
	.venv-bpy50/bin/python scripts/demo.py --zip $(ZIP) --sample sample_blend/sample.blend --out build/demo \
		--block sample_blend/block.blend

# .venv-cvnew holds the newest OpenCV wheel, timed beside the fastest one (4.11, in .venv).
bench: .venv/.installed .venv-cvnew/.installed .venv-bpy50/.installed $(ZIP)
	.venv/bin/python -m bench
	.venv/bin/python -m bench.block
	.venv/bin/python -m bench.lines
	.venv-bpy50/bin/python -m bench.blender_drag --zip $(ZIP)
	.venv-bpy50/bin/python -m bench.mesh_ray --zip $(ZIP)
	.venv-bpy50/bin/python -m bench.blender_colmap --zip $(ZIP)

clean:
	rm -rf .venv .venv-np124 .venv-bpy42 .venv-bpy50 .venv-bpy53 .venv-cvnew build dist .pytest_cache .ruff_cache
