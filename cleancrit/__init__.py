"""cleancrit: environments, plotting and experiment tools around crit_core and algos/."""

__version__ = "0.1.0"
