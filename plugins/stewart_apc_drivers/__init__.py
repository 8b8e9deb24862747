"""First-party hardware drivers, registered under the ``stewart_apc.drivers`` entry points."""
