"""Ground segment: radio link, CCSDS/PUS codec, command authentication, dictionary, archive,
operator tools.
"""
