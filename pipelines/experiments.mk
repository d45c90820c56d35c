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

# The synthetic dataset "synth" (issue 5: generated recordings -> onral-extract), always run;
# pipelines/synth.mk appends it to DATASETS and defines its generate and extract rules.
-include $(PIPELINES)/synth.mk

# Per-dataset learn settings (docs/learn.md: why these thresholds).
LEARN_ARGS_cy101 := --min-positive 15 --min-negative 15
LEARN_ARGS_ispy32 := --min-positive 4 --min-negative 4

.PHONY: experiments learn runs figures report
.DELETE_ON_ERROR:
# Every artefact is kept: none is an intermediate for make to delete.
.SECONDARY:

experiments: learn report
	@echo "experiments: done for: $(if $(DATASETS),$(EXP_DATASETS),no published dataset in $(DATA_DIR))$(if $(QUICK), (quick))"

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

# ---------------------------------------------------------------------------------------------
# The On-RAL runs (issue 4, docs/experiments.md). One run = one (dataset, N, strategy, seed);
# its target is curve.csv, written last and atomically, so an interrupted run is simply rerun
# and `make -j2` runs independent runs side by side. A run depends on its panel config, the
# dataset's learn output and the binary: changing one config reruns only its runs.
# QUICK=1: one dataset, N = 1, 2 seeds, 3 batches, 200 test trials, under $(OUT_DIR)/quick.
STRATEGIES := random-legal repeated-assembly itrs
ifdef QUICK
ROOT := $(OUT_DIR)/quick
EXP_DATASETS := $(firstword $(DATASETS))
SEEDS := 1 2
PANEL_NS := 1
RUN_ARGS := --set num_batches=3 --set num_test_trials=200
SWEEP_ALPHAS := 1 4
SWEEP_BETAS := 40
SWEEP_SEEDS := 1
else
ROOT := $(OUT_DIR)
EXP_DATASETS := $(DATASETS)
SEEDS := 1 2 3 4 5 6 7 8 9 10
PANEL_NS := 1 2
RUN_ARGS :=
SWEEP_ALPHAS := 0 1 4 16
SWEEP_BETAS := 0 10 40 160
SWEEP_SEEDS := 1 2 3
endif
THREADS ?= 1
PANELS := $(foreach d,$(EXP_DATASETS),$(foreach n,$(PANEL_NS),$(d)_n$(n)))

# $(1) panel (<dataset>_n<N>), $(2) dataset, $(3) strategy, $(4) seed, $(5) run folder, $(6) extra args
define RUN_RULE
$(5)/curve.csv: $(PIPELINES)/configs/$(1).json $(OUT_DIR)/$(2)/observation_model.csv $(BIN)/onral-experiment
	@mkdir -p $(5)
	$(BIN)/onral-experiment --config $(PIPELINES)/configs/$(1).json --dataset-dir $(OUT_DIR)/$(2) --set strategy=$(3) --seed $(4) --threads $(THREADS) $(RUN_ARGS) $(6) --out $(5) 2> $(5)/log.txt || { cat $(5)/log.txt >&2; exit 1; }
endef
RUN_CURVES :=
$(foreach p,$(PANELS),$(foreach st,$(STRATEGIES),$(foreach s,$(SEEDS),\
  $(eval $(call RUN_RULE,$(p),$(firstword $(subst _, ,$(p))),$(st),$(s),$(ROOT)/runs/$(p)/$(st)/seed$(s),))\
  $(eval RUN_CURVES += $(ROOT)/runs/$(p)/$(st)/seed$(s)/curve.csv))))
# Fig. 6: the alpha x beta sweep of ITRS on CY101, N = 1.
SWEEP_CURVES :=
ifneq ($(filter cy101,$(EXP_DATASETS)),)
$(foreach a,$(SWEEP_ALPHAS),$(foreach b,$(SWEEP_BETAS),$(foreach s,$(SWEEP_SEEDS),\
  $(eval $(call RUN_RULE,cy101_n1,cy101,itrs,$(s),$(ROOT)/sweep/a$(a)_b$(b)/seed$(s),--set alpha=$(a) --set beta=$(b)))\
  $(eval SWEEP_CURVES += $(ROOT)/sweep/a$(a)_b$(b)/seed$(s)/curve.csv))))
endif

runs: $(RUN_CURVES) $(SWEEP_CURVES)

# Aggregation (mean and 95% intervals), gnuplot figures (PNG + SVG), Ceres fits, report.
$(ROOT)/figures/summary.json: $(RUN_CURVES) $(SWEEP_CURVES) $(PIPELINES)/aggregate.py
	python3 $(PIPELINES)/aggregate.py --root $(ROOT) --panels "$(PANELS)" --strategies "$(STRATEGIES)" --seeds "$(SEEDS)" --sweep-alphas "$(if $(SWEEP_CURVES),$(SWEEP_ALPHAS))" --sweep-betas "$(SWEEP_BETAS)" --sweep-seeds "$(SWEEP_SEEDS)" --out $(ROOT)/figures

$(ROOT)/figures/done.txt: $(ROOT)/figures/summary.json $(wildcard $(PIPELINES)/*.gp)
	bash $(PIPELINES)/plot.sh $(ROOT)/figures
	@date > $@

figures: $(ROOT)/figures/done.txt

$(ROOT)/report.md: $(ROOT)/figures/done.txt $(PIPELINES)/report.py
	python3 $(PIPELINES)/report.py --figures $(ROOT)/figures --out $@

report: $(ROOT)/report.md
