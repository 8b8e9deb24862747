"""The ``devices`` rig simulator: the hexapod controller, the EPOS2 and the load-cell
amplifier of a rig file's ``[simulation]`` as peers that speak the real protocols, in one
separate process (:mod:`.process`), or served on their own (:mod:`.plugin`,
``stewart-apc simulate rig``)."""
