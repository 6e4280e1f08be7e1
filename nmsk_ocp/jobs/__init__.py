"""The table of ``nmsk`` commands (:data:`COMMANDS`), one entry point per job (:func:`run_job`)
and the inputs of ``nmsk animate``.
"""

from nmsk_ocp.base.lazy import lazy_exports

#: public name -> the submodule that defines it (the submodules themselves too)
PUBLIC = {
    "animation_inputs": "animation_inputs", "run": "run", "JOBS": "run", "load_job_config": "run",
    "COMMAND_CHECKERS": "run", "check_config": "run", "run_job": "run",
    "commands": "commands", "COMMANDS": "commands", "Command": "commands", "command": "commands",
    "write_resolved_config": "commands", "resolved": "resolved", "runners": "runners",
}

__all__ = [n for n, m in PUBLIC.items() if m in ("run", "commands")]

__getattr__, __dir__ = lazy_exports(__name__, PUBLIC, globals())
