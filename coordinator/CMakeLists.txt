# The coordinator role and the `sprayplan` command-line front door.
