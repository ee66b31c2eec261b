"""Slave scripts of the project's FMUs.

Each module here is handed to pythonfmu as the FMU's script; its stem is the
slave module name inside the FMU and must be unique across the project.
"""
