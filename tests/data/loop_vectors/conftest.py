"""``generate.py`` is the script that writes these vectors against one commit of the Python
laws, not a module of the test suite: pytest does not import it (``--doctest-modules``)."""

collect_ignore = ["generate.py", "bridge_arm.py"]
