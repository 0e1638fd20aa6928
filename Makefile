# Front door. The README's two commands are `make run` and `make test`; both set themselves up.
# Everything else here is a convenience over scripts/ and the `groundstation` CLI.

VENV := .venv
PY   := $(VENV)/bin/python
GS   := $(VENV)/bin/groundstation
NATIVE_DIRS := $(wildcard deck_firmware/Makefile cf_firmware_patch/Makefile)

.PHONY: setup run test lint native-test pytest bench default-model train-real clean

setup:
	@bash scripts/setup.sh

run: setup
	@bash scripts/run.sh

test: setup lint native-test pytest

lint:
	$(VENV)/bin/lint-imports --no-cache
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

native-test:
	@for mk in $(NATIVE_DIRS); do $(MAKE) -s -C $$(dirname $$mk) test || exit 1; done

# pytest exits 5 when it collects nothing; an empty selection is not a failure.
pytest:
	@$(PY) -m pytest $(PYTEST_ARGS); rc=$$?; if [ $$rc -eq 5 ]; then echo "no tests collected"; exit 0; fi; exit $$rc

bench: setup
	@bash scripts/bench.sh

# The shipped default model (models/default), trained on synthetic data; reproducible bit for bit.
default-model: setup
	$(PY) -m training.recipes.default_model

# A model trained on the authors' real flights (models/real), reproducible bit for bit where the data is
# the same: the flights are listed in training/recipes/real_model.yaml, the held-out ones in
# training/recipes/real.yaml. Skips, with a message, where the data is absent.
SUITE ?= ../shared/data/crazyflie-suite
train-real: setup
	@if [ ! -d "$(SUITE)" ]; then echo "train-real: skipped: the real flights are not at $(SUITE) (set SUITE=DIR)"; \
	else $(PY) -m training.recipes.real_model --data-root $(SUITE); fi

clean:
	rm -rf $(VENV) build deck_firmware/build cf_firmware_patch/build
