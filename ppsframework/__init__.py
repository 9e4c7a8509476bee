"""ppsframework: learning to move, reach and grasp in peripersonal space (Juett & Kuipers).

The core: hook specifications and the plugin manager, the data that crosses the senses boundary,
the protocols plugins implement, configuration schemas and the console scripts.  The core never
imports a simulator, ``actions/`` or ``plugins/``; it reaches plugins only through the manager.
"""

__version__ = "0.1.0"
