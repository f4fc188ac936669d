# The worker role: receives patches over a transport and solves them with sprayplan::core.
