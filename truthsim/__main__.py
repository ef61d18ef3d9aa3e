from .make_cases import main

main()
