"""What runs inside the FMUs: interface tables, physics, the one sampler and the pythonfmu runtime.

Standard library only, except the pythonfmu glue (``runtime`` and the ``*_fmu`` modules). On the
host this folder is the package ``isofmu.fmu`` (the tools import the kernel, the tables and the
sampler from it); inside an FMU the build ships the modules that FMU needs as a package named
after the FMU's build identity (see ``isofmu.fmus``), with relative imports, so FMUs and builds
loaded into one host interpreter never share a module.
"""
