// Open every folded table before printing, so that the PDF holds all rows; close them again after.
(function () {
  var opened = [];
  window.addEventListener("beforeprint", function () {
    document.querySelectorAll("details.rotref-table-all").forEach(function (d) {
      if (!d.open) { d.open = true; opened.push(d); }
    });
  });
  window.addEventListener("afterprint", function () {
    opened.forEach(function (d) { d.open = false; });
    opened = [];
  });
})();

// sphinxcontrib-bibtex marks the reference list role="list" although its items are doc-biblioentry
// entries with backlinks (an ARIA error for screen readers: list children must be listitems)
document.addEventListener("DOMContentLoaded", function () {
  document.querySelectorAll('.citation-list[role="list"]').forEach(function (e) { e.removeAttribute("role"); });
});
