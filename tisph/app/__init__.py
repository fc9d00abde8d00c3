"""The application layer: the one run sequence (``runner``), the Python API, the command
line, ``bench``, ``resume``, the fuzzer, re-analysis and the ``render`` command. It sits on
top and may import every layer below; nothing below imports it."""
