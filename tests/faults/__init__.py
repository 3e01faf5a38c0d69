"""The fault-injection helpers of the reliability tests, as a package (pytest puts ``tests/`` on
the path, the long-form scripts in ``scripts/`` put it there once):

- ``scenarios``: the fault scenarios (kill, Ctrl-C, fork, a dying server), also runnable as a
  script (``python scenarios.py NAME``), which is how a sandbox runs them as another user;
- ``sandbox``: a world-readable copy of the package, its dependencies and the server, and the
  test users, for running scenarios unprivileged;
- ``fuzz``: a raw iceoryx2 client that sends malformed requests;
- ``soak``: a long run that samples memory, file descriptors and shared memory on both sides.
"""
