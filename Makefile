# Front door. The README's two commands are `make run` and `make test`; both set themselves up.
# Everything else here is a convenience over scripts/ and the `groundstation` CLI.

VENV := .venv
PY   := $(VENV)/bin/python
GS   := $(VENV)/bin/groundstation
NATIVE_DIRS := $(wildcard deck_firmware/Makefile cf_firmware_patch/Makefile)

.PHONY: setup run test lint native-test pytest bench default-model clean

setup:
	@bash scripts/setup.sh

run: setup
	@bash scripts/run.sh

test: setup lint native-test pytest

lint:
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

clean:
	rm -rf $(VENV) build deck_firmware/build cf_firmware_patch/build
