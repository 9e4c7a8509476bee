"""Built-in plugins of ppsframework, each declared under the ``ppsframework`` entry-point group."""
