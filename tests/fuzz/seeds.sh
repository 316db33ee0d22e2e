# The seeds folder of each target (bk-tests' Target::seeds), for run.sh and
# minimise.sh: `. seeds.sh; seeds=$(seeds_of TARGET)`.
seeds_of() {
  case $1 in
  policy-body) echo policy ;;
  lowstate-crc) echo lowstate ;;
  recover) echo recording ;;
  *) echo "$1" ;;
  esac
}
