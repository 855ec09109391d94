"""A survey of a road network: many drives by several cars, each estimated, matched per direction
of travel to the network's sections and aggregated into one table and map (docs/survey.md).

The workflow in workflow/survey/ runs the stages (:mod:`roadest.survey.stages`); the config is
checked by :func:`roadest.survey.config.read` before any job runs.
"""

from .config import NOMINAL, SCHEMA, Drive, Survey, SurveyError, load, read

__all__ = ["NOMINAL", "SCHEMA", "Drive", "Survey", "SurveyError", "load", "read"]
