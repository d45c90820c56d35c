# The synthetic dataset "synth" (docs/synth.md), included by experiments.mk right
# after DATASETS is defined: always run, with or without the published datasets.
#   onral-synth -> $(OUT_DIR)/synth/recordings/      (generated once; SYNTH_OBJECTS=40 or
#                                                     SYNTH_TRIALS=6 on the command line adds)
#   onral-extract -> $(OUT_DIR)/synth/extract_look/, extract/  (staging: features/, labels.csv,
#                                                     cache): as in CY101, color and shape only
#                                                     for look (the other behaviors' camera is
#                                                     monochrome: docs/synth.md)
#   synth_sync.sh -> $(OUT_DIR)/synth/features/, labels.csv, extract.sha256 (content changes only)
#   onral-learn (experiments.mk's rule, with its per-behavior cache) -> cv/, models/, Theta
# Extraction runs on every `make experiments` (0.7 s for 900 cached trials) so recordings added
# by hand are seen; only changed content gets new timestamps, so nothing downstream reruns
# when nothing changed.
# SYNTH=0 leaves it out (published datasets only).
ifneq ($(SYNTH),0)
DATASETS += synth

SYNTH_OBJECTS ?= 30
SYNTH_TRIALS ?= 5
SYNTH_SEED ?= 1
SYNTH_THREADS ?= 2
SYNTH_DIR := $(OUT_DIR)/synth
SYNTH_RECORDINGS := $(SYNTH_DIR)/recordings
# onral-extract settings: CY101's widths (docs/design.md) and modalities per behavior.
SYNTH_EXTRACT_ARGS ?= --threads $(SYNTH_THREADS)
SYNTH_LOOK_MODALITIES ?= color,surf,shape
SYNTH_OTHER_MODALITIES ?= surf,flow,audio,vibro,haptics,fingers
SYNTH_OTHER_BEHAVIORS := grasp,lift,hold,shake,drop,push,tap,poke,press
# 30 objects: ISPY32's thresholds (a color or a fill level has 4-8 positive objects).
LEARN_ARGS_synth := --min-positive 4 --min-negative 4

.PHONY: synth-force

# Generate once; SYNTH_OBJECTS / SYNTH_TRIALS / SYNTH_SEED given explicitly (command line or
# environment) rerun the generator, which writes only the trials and objects not yet there.
ifneq ($(filter command line environment,$(origin SYNTH_OBJECTS) $(origin SYNTH_TRIALS) $(origin SYNTH_SEED)),)
$(SYNTH_RECORDINGS)/synth.json: synth-force
endif
$(SYNTH_RECORDINGS)/synth.json:
	@mkdir -p $(SYNTH_DIR)
	$(call say,synth: generating recordings)
	$(Q)$(BIN)/onral-synth --out $(SYNTH_RECORDINGS) --objects $(SYNTH_OBJECTS) --trials $(SYNTH_TRIALS) --seed $(SYNTH_SEED) --threads $(SYNTH_THREADS) --quiet

# Extract (cached per trial), then bring features/ and labels.csv up to date by content. The
# target is the stamp, whose recipe always runs: make re-reads its time afterwards, so learn
# reruns exactly when the stamp changed. labels.csv (the learn pattern rule's prerequisite)
# comes with it; its empty recipe keeps it from the import rule and from spurious reruns.
$(SYNTH_DIR)/extract.sha256: $(SYNTH_RECORDINGS)/synth.json $(BIN)/onral-extract synth-force
	$(call say,extract: synth)
	$(Q)$(BIN)/onral-extract --recordings $(SYNTH_RECORDINGS) --out $(SYNTH_DIR)/extract_look --behaviors look --modalities $(SYNTH_LOOK_MODALITIES) $(SYNTH_EXTRACT_ARGS) 2> $(SYNTH_DIR)/extract_look.log || { cat $(SYNTH_DIR)/extract_look.log >&2; exit 1; }
	@tail -n 1 $(SYNTH_DIR)/extract_look.log
	$(Q)$(BIN)/onral-extract --recordings $(SYNTH_RECORDINGS) --out $(SYNTH_DIR)/extract --behaviors $(SYNTH_OTHER_BEHAVIORS) --modalities $(SYNTH_OTHER_MODALITIES) $(SYNTH_EXTRACT_ARGS) 2> $(SYNTH_DIR)/extract.log || { cat $(SYNTH_DIR)/extract.log >&2; exit 1; }
	@tail -n 1 $(SYNTH_DIR)/extract.log
	@bash $(PIPELINES)/synth_sync.sh $(SYNTH_DIR) $(SYNTH_DIR)/extract_look $(SYNTH_DIR)/extract

$(SYNTH_DIR)/labels.csv: $(SYNTH_DIR)/extract.sha256 ;

$(SYNTH_DIR)/costs.csv: $(PIPELINES)/synth_costs.csv
	@mkdir -p $(SYNTH_DIR)
	$(Q)cp $< $@

# Extra prerequisites of experiments.mk's learn rule: new feature content (the stamp) and the
# costs the runs read. onral-learn's per-behavior cache (learn_cache/) then recomputes only
# the behaviors whose inputs changed; it says which on stderr and in learn_changes.txt.
$(SYNTH_DIR)/learn_complete: $(SYNTH_DIR)/extract.sha256 $(SYNTH_DIR)/costs.csv $(PIPELINES)/synth.mk

synth-force:
endif
