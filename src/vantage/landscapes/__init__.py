"""Success landscapes: a policy's success after fine-tuning at each camera mount.

:mod:`.synthetic` ships functions with known optima (as BoTorch ships its test functions);
:mod:`.recorded` is the file format of a measured landscape and :mod:`.record` measures one
(``vantage landscape record``); :mod:`.replay` is the one offline ask/tell loop that runs a strategy
against either (``vantage landscape replay``). Nothing heavy is imported here.
"""
