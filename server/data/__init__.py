"""An experiment's data going out: the tidy export and its other tables, Psych-DS datasets and
the completion codes for a panel's approval."""
