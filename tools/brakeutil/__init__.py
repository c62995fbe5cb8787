"""Helpers every tool package uses.

paths -- the checkout's folders (found from this file, so a moved checkout works)
files -- the one atomic file writer and the marked-block replacement in documents
secoc -- the reference of the SecOC-style CAN frame authenticator (FV, AES-CMAC, sender, receiver)
secoc_keys -- the secret key file of secoc (strict loader, generator, the tools/secoc_keys.py command)
"""
