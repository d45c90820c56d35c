# The experiment pipeline, run by `make experiments` from the top-level Makefile:
# published dataset -> onral-import -> onral-learn -> ...  Each step's target is the file it
# writes last, so make reruns only what changed and resumes after an interruption.
# Variables: DATA_DIR, OUT_DIR (see the Makefile), BIN (folder of the onral binaries).
DATA_DIR ?= data/datasets
OUT_DIR ?= out
BIN ?= build/bin
PIPELINES := $(patsubst %/,%,$(dir $(lastword $(MAKEFILE_LIST))))

# Datasets whose published files are present in DATA_DIR.
DATASETS := $(foreach d,cy101 ispy32,$(if $(wildcard $(DATA_DIR)/$(d)/labels.csv $(DATA_DIR)/$(d)/cy101_labels.csv),$(d)))

# Per-dataset learn settings (docs/learn.md: why these thresholds).
LEARN_ARGS_cy101 := --min-positive 15 --min-negative 15
LEARN_ARGS_ispy32 := --min-positive 4 --min-negative 4

.PHONY: experiments learn
.DELETE_ON_ERROR:
# Every artefact is kept: none is an intermediate for make to delete.
.SECONDARY:

experiments: learn
	@echo "experiments: done for: $(if $(DATASETS),$(DATASETS),no published dataset in $(DATA_DIR))"

learn: $(foreach d,$(DATASETS),$(OUT_DIR)/$(d)/observation_model.csv)

# Import: labels.csv is written last, after features/ and costs.csv.
$(OUT_DIR)/%/labels.csv: $(BIN)/onral-import
	@mkdir -p $(OUT_DIR)
	$(BIN)/onral-import $* --source $(DATA_DIR)/$* --out $(OUT_DIR)/$* 2> $(OUT_DIR)/$*.import.log || { cat $(OUT_DIR)/$*.import.log >&2; exit 1; }
	@tail -n 1 $(OUT_DIR)/$*.import.log

# Learn: cross-validation, attribute selection, Theta, final models.
$(OUT_DIR)/%/observation_model.csv: $(OUT_DIR)/%/labels.csv $(BIN)/onral-learn $(PIPELINES)/experiments.mk
	$(BIN)/onral-learn run --dataset-dir $(OUT_DIR)/$* $(LEARN_ARGS_$*) > $(OUT_DIR)/$*/learn_summary.csv
	@cat $(OUT_DIR)/$*/learn_summary.csv
