"""The `roll` command: run plans, check specs, observe logs, ask Prolog questions, learn, report."""
