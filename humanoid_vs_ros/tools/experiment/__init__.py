"""
``hvs-experiment``: run one experiment of the node graph.

Experiment files (:mod:`.spec`), the orchestrator of the node graph (:mod:`.orchestrator`), its
monitor node (:mod:`.monitor`) and the command line (:mod:`.cli`).
"""
