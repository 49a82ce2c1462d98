"""cleancrit: environments, plotting and experiment tools around crit_core and algos/.

Importing the package registers the partially observed task ids (see cleancrit.pomdp).
"""

from cleancrit.pomdp import register_envs

__version__ = "0.1.0"
register_envs()
